//! Direct convolutions on NCHW tensors, with the kernel and bias held by the op: every
//! DEPTHWISE_CONV_2D of the two MediaPipe models (multiplier 1, 3×3, stride 1 or 2, SAME;
//! 20 in the mesh, 16 in the detector) and their first CONV_2D, on the 3-channel image
//! (3×3 stride 2 in the mesh, 5×5 stride 2 in the detector).
//!
//! Why our own op: tract-core 0.23 computes a depthwise convolution zone by zone, and
//! only the zone whose taps are all inside the input runs its vector kernel; the border
//! zones (a 1-pixel frame at 3×3 SAME) go through a generic walk with a bounds test per
//! tap. On these nets the planes are small (most are 16×16 or less, where the frame is
//! a quarter to nine tenths of the outputs), so that walk and its zone scanner were
//! ~8.7 % of a face fit (perf), more than the vector kernel's share of the same work.
//! A convolution of a 3-channel input it runs as a matrix product over an im2col of the
//! image, which packs 27 or 75 values per output first: the first convolution was
//! 0.73 ms of the detector's 2.35 and 0.43 of the mesh's 3.2 (per-node timing, one core).
//!
//! Here each input plane of a group is first copied into a zero-bordered buffer, with
//! its columns split by phase of the stride (column `x·s + dx` of the padded plane is
//! entry `x + dx / s` of phase `dx mod s`), so that every tap of every output is a read
//! at a unit-stride offset: each output row is `bias + Σ w · phase row` over the taps
//! (input channels of the group × kernel), [`LANES`] outputs at a time in registers, and
//! [`BLOCK`] output channels at once where the group has them (each read then feeds four
//! channels). The compiler vectorises it ([`crate::simd::wide`]); there is no border case.
//!
//! Padding as TFLite defines it (TF `conv2d` docs): SAME gives `⌈n/s⌉` outputs with
//! `max((out − 1)·s + k − n, 0)` zeros split with the odd one after (tract's
//! `SameUpper`); VALID gives `(n − k)/s + 1` and no zeros. Sums run in the order bias,
//! then the taps (input channel, row, column); tract's kernels sum in their own order
//! (and with FMA), so the two agree to rounding (the tests bound it): on the depthwise
//! convolutions the mesh's outputs came out bit-identical on the test face.

use super::tflite::Padding;
use crate::simd::wide;
use tract_core::internal::*;

/// A direct convolution of a rank-4 NCHW f32 tensor (module docs): `groups` groups, each
/// of `cin / groups` input and `cout / groups` output channels. Built by
/// [`DirectConv::depthwise`] or [`DirectConv::dense`] (the fields stay as built: the
/// packed kernel is derived from them).
#[derive(Clone, Debug)]
pub struct DirectConv {
    cin: usize,
    cout: usize,
    groups: usize,
    /// Kernel rows and columns.
    k: [usize; 2],
    /// Strides along H and W.
    stride: [usize; 2],
    same: bool,
    /// `kernel[((co · cin_g + ci) · kh + dy) · kw + dx]` (`ci` within the group).
    kernel: Vec<f32>,
    bias: Vec<f32>,
    /// The kernel as [`DirectConv::convolve`] reads it: per block of output channels (of
    /// [`BLOCK`], or 1 for a group's last channels), tap-major (`[tap][channel]`).
    packed: Vec<f32>,
}

/// Equal when every field is, the weights compared as bits (an equivalence, which tract's
/// op identity needs; `f32`'s `==` is not one, because of NaN).
impl PartialEq for DirectConv {
    fn eq(&self, other: &Self) -> bool {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (self.cin, self.cout, self.groups, self.k, self.stride, self.same)
            == (other.cin, other.cout, other.groups, other.k, other.stride, other.same)
            && bits(&self.kernel) == bits(&other.kernel)
            && bits(&self.bias) == bits(&other.bias)
    }
}

impl Eq for DirectConv {}

/// Output length and zeros before, along one axis of `n` inputs (module docs).
fn axis(n: usize, k: usize, s: usize, same: bool) -> (usize, usize) {
    if same {
        let out = n.div_ceil(s);
        let total = ((out.max(1) - 1) * s + k).saturating_sub(n);
        (out, total / 2)
    } else {
        ((n.saturating_sub(k)) / s + usize::from(n >= k), 0)
    }
}

/// Lanes of [`convolve_row`]'s accumulators: one AVX register.
const LANES: usize = 8;
/// Output channels a row pass computes at once, where the group has that many.
const BLOCK: usize = 4;

impl DirectConv {
    /// From a TFLite DEPTHWISE_CONV_2D (multiplier 1): its `1HWC` kernel (`[1, kh, kw, c]`,
    /// flattened) and `c` biases.
    pub fn depthwise(
        kernel_1hwc: &[f32],
        k: [usize; 2],
        c: usize,
        bias: Vec<f32>,
        stride: [usize; 2],
        padding: Padding,
    ) -> TractResult<Self> {
        ensure!(
            kernel_1hwc.len() == k[0] * k[1] * c,
            "depthwise kernel of {} values for {k:?}×{c}",
            kernel_1hwc.len()
        );
        let mut kernel = vec![0.0; kernel_1hwc.len()];
        for (i, v) in kernel_1hwc.iter().enumerate() {
            // 1HWC index (dy · kw + dx) · c + ch → ours (ch · kh + dy) · kw + dx.
            let (tap, ch) = (i / c, i % c);
            kernel[ch * k[0] * k[1] + tap] = *v;
        }
        Self::new(c, c, c, k, kernel, bias, stride, padding)
    }

    /// From a TFLite CONV_2D: its `OHWI` kernel (`[cout, kh, kw, cin]`, flattened) and
    /// `cout` biases.
    pub fn dense(
        kernel_ohwi: &[f32],
        k: [usize; 2],
        cin: usize,
        cout: usize,
        bias: Vec<f32>,
        stride: [usize; 2],
        padding: Padding,
    ) -> TractResult<Self> {
        let taps = k[0] * k[1];
        ensure!(
            kernel_ohwi.len() == cout * taps * cin,
            "kernel of {} values for {cout}×{k:?}×{cin}",
            kernel_ohwi.len()
        );
        let mut kernel = vec![0.0; kernel_ohwi.len()];
        for (i, v) in kernel_ohwi.iter().enumerate() {
            // OHWI index (co · taps + tap) · cin + ci → ours (co · cin + ci) · taps + tap.
            let (co, tap, ci) = (i / (taps * cin), i / cin % taps, i % cin);
            kernel[(co * cin + ci) * taps + tap] = *v;
        }
        Self::new(cin, cout, 1, k, kernel, bias, stride, padding)
    }

    #[allow(clippy::too_many_arguments)]
    fn new(
        cin: usize,
        cout: usize,
        groups: usize,
        k: [usize; 2],
        kernel: Vec<f32>,
        bias: Vec<f32>,
        stride: [usize; 2],
        padding: Padding,
    ) -> TractResult<Self> {
        ensure!(bias.len() == cout, "bias of {} values for {cout} channels", bias.len());
        ensure!(stride[0] > 0 && stride[1] > 0 && k[0] > 0 && k[1] > 0, "kernel {k:?} at stride {stride:?}");
        ensure!(
            groups > 0 && cin % groups == 0 && cout % groups == 0,
            "{groups} groups of {cin} → {cout} channels"
        );
        ensure!(kernel.len() == cout * (cin / groups) * k[0] * k[1], "kernel of {} values", kernel.len());
        let taps = (cin / groups) * k[0] * k[1];
        let mut packed = Vec::with_capacity(kernel.len());
        for g in 0..groups {
            for (co, b) in Self::blocks(cout / groups) {
                let first = g * (cout / groups) + co;
                for t in 0..taps {
                    packed.extend((first..first + b).map(|c| kernel[c * taps + t]));
                }
            }
        }
        Ok(DirectConv { cin, cout, groups, k, stride, same: padding == Padding::Same, kernel, bias, packed })
    }

    /// The blocks of a group's `cout_g` output channels: (first channel, channels).
    fn blocks(cout_g: usize) -> impl Iterator<Item = (usize, usize)> {
        let full = cout_g / BLOCK * BLOCK;
        (0..full).step_by(BLOCK).map(|c| (c, BLOCK)).chain((full..cout_g).map(|c| (c, 1)))
    }

    /// Output sides for an `h`×`w` input.
    fn out_shape(&self, h: usize, w: usize) -> [usize; 2] {
        [axis(h, self.k[0], self.stride[0], self.same).0, axis(w, self.k[1], self.stride[1], self.same).0]
    }

    /// The convolution of `src` (`n` images of `cin` planes of `h`×`w`) into `out` (`n`
    /// images of `cout` planes of the output shape).
    fn convolve(&self, src: &[f32], n: usize, h: usize, w: usize, out: &mut [f32]) {
        let [kh, kw] = self.k;
        let [sh, sw] = self.stride;
        let (oh, top) = axis(h, kh, sh, self.same);
        let (ow, left) = axis(w, kw, sw, self.same);
        if oh == 0 || ow == 0 {
            return;
        }
        let (cin_g, cout_g) = (self.cin / self.groups, self.cout / self.groups);
        // The padded plane: every row and column a tap of an output can read.
        let ph = (oh - 1) * sh + kh;
        let pw = (ow - 1) * sw + kw;
        // Phase q holds padded columns q, q + sw, …: `qw` entries each (the longest).
        let qw = pw.div_ceil(sw);
        let plane_len = sw * ph * qw;
        let mut padded = vec![0.0f32; cin_g * plane_len + LANES];
        // Where tap (ci, dy, dx) of output row 0 starts in `padded`; row y adds `y · sh · qw`.
        let taps_at: Vec<usize> = (0..cin_g * kh * kw)
            .map(|t| {
                let (ci, dy, dx) = (t / (kh * kw), t / kw % kh, t % kw);
                ci * plane_len + ((dx % sw) * ph + dy) * qw + dx / sw
            })
            .collect();
        let taps_per = cin_g * kh * kw;
        let out_len = oh * ow;
        for img in 0..n {
            for g in 0..self.groups {
                for ci in 0..cin_g {
                    let plane = &src[((img * self.cin) + g * cin_g + ci) * h * w..][..h * w];
                    pad_plane(plane, w, top, left, [ph, qw], sw, &mut padded[ci * plane_len..][..plane_len]);
                }
                let outs = &mut out[(img * self.cout + g * cout_g) * out_len..][..cout_g * out_len];
                let packed = &self.packed[g * cout_g * taps_per..][..cout_g * taps_per];
                let bias = &self.bias[g * cout_g..][..cout_g];
                wide(
                    #[inline(always)]
                    || {
                        let mut planes = outs.chunks_exact_mut(out_len);
                        for (co, b) in Self::blocks(cout_g) {
                            let w = &packed[co * taps_per..][..b * taps_per];
                            let mut next = || planes.next().expect("a plane per channel");
                            if b == BLOCK {
                                let o: [&mut [f32]; BLOCK] = std::array::from_fn(|_| next());
                                let bias = std::array::from_fn(|i| bias[co + i]);
                                convolve_plane(o, ow, sh * qw, &padded, &taps_at, w, bias);
                            } else {
                                convolve_plane([next()], ow, sh * qw, &padded, &taps_at, w, [bias[co]]);
                            }
                        }
                    },
                );
            }
        }
    }
}

/// `plane` (rows of `w`) into `padded` (`sw` phases of `ph` rows of `qw`), at `top` rows
/// and `left` columns of zeros (module docs). Cells outside the input are left as they
/// are: zero, since every plane writes the same cells.
fn pad_plane(
    plane: &[f32],
    w: usize,
    top: usize,
    left: usize,
    [ph, qw]: [usize; 2],
    sw: usize,
    padded: &mut [f32],
) {
    let pw = qw * sw;
    for (y, row) in plane.chunks_exact(w).enumerate().take(ph.saturating_sub(top)) {
        let py = y + top;
        if sw == 1 {
            let n = w.min(pw.saturating_sub(left));
            padded[py * qw + left..][..n].copy_from_slice(&row[..n]);
            continue;
        }
        if sw == 2 {
            // Input column x is padded column x + left: of phase (x + left) mod 2, entry
            // (x + left) / 2. Pairs (x, x + 1) from x = 0 go to the two phases at entries
            // a0 + i and b0 + i (entries past the padded width, which no tap reads, may
            // be dropped).
            let (even, odd) = padded[py * qw..].split_at_mut(ph * qw);
            let (even, odd) = (&mut even[..qw], &mut odd[..qw]);
            let (a, b, a0, b0) = if left % 2 == 0 {
                (even, odd, left / 2, left / 2)
            } else {
                (odd, even, left / 2, left / 2 + 1)
            };
            let pairs = row.chunks_exact(2);
            let last = pairs.remainder().first().copied();
            for ((a, b), pair) in a[a0..].iter_mut().zip(b[b0..].iter_mut()).zip(pairs) {
                *a = pair[0];
                *b = pair[1];
            }
            if let (Some(v), Some(d)) = (last, a.get_mut(a0 + w / 2)) {
                *d = v;
            }
            continue;
        }
        pad_row(row, py, left, [ph, qw], sw, padded);
    }
}

/// Row `row` of a plane into padded row `py` of every phase, for any stride `sw`: the
/// general case of [`pad_plane`], and the reference its `sw` = 1 and 2 paths are tested
/// against.
fn pad_row(row: &[f32], py: usize, left: usize, [ph, qw]: [usize; 2], sw: usize, padded: &mut [f32]) {
    for q in 0..sw {
        // Input columns x ≡ q − left (mod sw) land in phase q, one entry apart.
        let x0 = (q + sw - left % sw) % sw;
        let dst = &mut padded[(q * ph + py) * qw..][..qw];
        let from = row.iter().skip(x0).step_by(sw);
        for (d, v) in dst.iter_mut().skip((x0 + left) / sw).zip(from) {
            *d = *v;
        }
    }
}

/// B output planes (rows of `ow`) of one group: row y of plane b is
/// `bias[b] + Σ_t w[t][b] · padded[y · row_step + at[t] + x]` (the convolution, module
/// docs; `w` tap-major), LANES outputs of each of the B channels at a time, held in
/// registers across the taps; each read feeds the B channels. A last partial group of
/// lanes is computed whole and only its outputs kept: `padded` has LANES values of
/// slack after its last row, so its reads stay in bounds.
#[inline(always)]
fn convolve_plane<const B: usize>(
    o: [&mut [f32]; B],
    ow: usize,
    row_step: usize,
    padded: &[f32],
    at: &[usize],
    w: &[f32],
    bias: [f32; B],
) {
    let oh = o[0].len() / ow;
    for y in 0..oh {
        let base = y * row_step;
        for x in (0..ow).step_by(LANES) {
            let mut acc = bias.map(|b| [b; LANES]);
            for (&a, w) in at.iter().zip(w.chunks_exact(B)) {
                let r: &[f32; LANES] = padded[base + a + x..][..LANES].try_into().expect("LANES values");
                let w: &[f32; B] = w.try_into().expect("B weights");
                for b in 0..B {
                    for j in 0..LANES {
                        acc[b][j] += w[b] * r[j];
                    }
                }
            }
            let n = LANES.min(ow - x);
            for b in 0..B {
                let dst = &mut o[b][y * ow + x..][..n];
                match <&mut [f32; LANES]>::try_from(&mut *dst) {
                    Ok(d) => *d = acc[b],
                    // Element by element: a copy of a run of unknown length is a `memcpy` call.
                    Err(_) => dst.iter_mut().zip(acc[b]).for_each(|(d, a)| *d = a),
                }
            }
        }
    }
}

impl Op for DirectConv {
    fn name(&self) -> StaticName {
        "DirectConv".into()
    }

    op_as_typed_op!();
}

impl EvalOp for DirectConv {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let shape = input.shape();
        ensure!(
            shape.len() == 4 && shape[1] == self.cin,
            "DirectConv of {} channels on shape {shape:?}",
            self.cin
        );
        let (n, h, w) = (shape[0], shape[2], shape[3]);
        let [oh, ow] = self.out_shape(h, w);
        super::graph::eval_f32(&input, &[n, self.cout, oh, ow], |src, out| self.convolve(src, n, h, w, out))
    }
}

impl TypedOp for DirectConv {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let fact = inputs[0];
        ensure!(fact.datum_type == f32::datum_type(), "DirectConv on {:?}", fact.datum_type);
        let shape = fact.shape.as_concrete().ok_or_else(|| format_err!("DirectConv needs a fixed shape"))?;
        ensure!(
            shape.len() == 4 && shape[1] == self.cin,
            "DirectConv of {} channels on shape {shape:?}",
            self.cin
        );
        let [oh, ow] = self.out_shape(shape[2], shape[3]);
        Ok(tvec!(f32::fact([shape[0], self.cout, oh, ow])))
    }

    as_op!();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pad_plane`'s copy paths for strides 1 and 2 against the general row loop
    /// (`pad_row`), over every cell a tap reads, for both paddings, odd and even
    /// widths and left borders 0–3 (kernels 1–7 wide).
    #[test]
    fn the_stride_1_and_2_pad_paths_fill_what_the_taps_read_as_the_general_loop_does() {
        for sw in [1, 2] {
            for w in [1, 2, 5, 8, 13, 16] {
                for kw in 1..=7 {
                    for same in [false, true] {
                        let (h, kh, sh) = (3, 3, 1);
                        let ((oh, top), (ow, left)) = (axis(h, kh, sh, same), axis(w, kw, sw, same));
                        if oh == 0 || ow == 0 {
                            continue;
                        }
                        let (ph, pw) = ((oh - 1) * sh + kh, (ow - 1) * sw + kw);
                        let qw = pw.div_ceil(sw);
                        let plane: Vec<f32> = (0..h * w).map(|i| 1.0 + i as f32).collect();
                        let mut fast = vec![0.0f32; sw * ph * qw];
                        pad_plane(&plane, w, top, left, [ph, qw], sw, &mut fast);
                        let mut general = vec![0.0f32; sw * ph * qw];
                        for (y, row) in plane.chunks_exact(w).enumerate().take(ph.saturating_sub(top)) {
                            pad_row(row, y + top, left, [ph, qw], sw, &mut general);
                        }
                        // Padded column px of row py sits in phase px mod sw at entry px / sw;
                        // output (y, x)'s tap (dy, dx) reads column x·sw + dx of row y·sh + dy.
                        for (y, dy, x, dx) in (0..oh).flat_map(|y| {
                            (0..kh).flat_map(move |dy| {
                                (0..ow).flat_map(move |x| (0..kw).map(move |dx| (y, dy, x, dx)))
                            })
                        }) {
                            let (py, px) = (y * sh + dy, x * sw + dx);
                            let at = ((px % sw) * ph + py) * qw + px / sw;
                            let case = format!("sw {sw} w {w} kw {kw} same {same}: row {py} column {px}");
                            assert_eq!(fast[at], general[at], "{case}");
                            // And both hold the input there (zero in the border).
                            let want = match (py.checked_sub(top), px.checked_sub(left)) {
                                (Some(iy), Some(ix)) if iy < h && ix < w => plane[iy * w + ix],
                                _ => 0.0,
                            };
                            assert_eq!(fast[at], want, "{case}");
                        }
                    }
                }
            }
        }
    }
    use tract_core::ops::cnn::{Conv, KernelFormat, PaddingSpec, PoolSpec};
    use tract_core::ops::nn::DataFormat;

    /// tract's own `Conv` (NCHW, OHWI kernel `kernel` of shape `kshape`, `group` groups)
    /// on `x`, giving `cout` channels, in a typed model optimised as the graph's are.
    #[allow(clippy::too_many_arguments)]
    fn tracts(
        x: &Tensor,
        kernel: &[f32],
        kshape: [usize; 4],
        group: usize,
        cout: usize,
        bias: &[f32],
        stride: [usize; 2],
        padding: Padding,
    ) -> Tensor {
        let cin = x.shape()[1];
        let mut model = TypedModel::default();
        let src = model.add_source("x", f32::fact(x.shape())).unwrap();
        let wk = model.add_const("k", Tensor::from_shape(&kshape, kernel).unwrap()).unwrap();
        let wb = model.add_const("b", Tensor::from_shape(&[cout], bias).unwrap()).unwrap();
        let conv = Conv {
            pool_spec: PoolSpec {
                data_format: DataFormat::NCHW,
                kernel_shape: tvec!(kshape[1], kshape[2]),
                padding: match padding {
                    Padding::Same => PaddingSpec::SameUpper,
                    Padding::Valid => PaddingSpec::Valid,
                },
                dilations: Some(tvec!(1, 1)),
                strides: Some(tvec!(stride[0], stride[1])),
                input_channels: cin,
                output_channels: cout,
            },
            kernel_fmt: KernelFormat::OHWI,
            group,
            q_params: None,
        };
        let y = model.wire_node("conv", conv, &[src, wk, wb]).unwrap();
        model.select_output_outlets(&y).unwrap();
        let plan = model.into_optimized().unwrap().into_runnable().unwrap();
        plan.run(tvec!(x.clone().into_tvalue())).unwrap().remove(0).into_tensor()
    }

    /// (images, input channels, output channels (0: depthwise), kernel, h, w, stride, padding)
    type Case = (usize, usize, usize, [usize; 2], usize, usize, [usize; 2], Padding);

    fn check(cases: &[Case]) {
        for &(n, cin, cout, k, h, w, stride, padding) in cases {
            let depthwise = cout == 0;
            let cout = if depthwise { cin } else { cout };
            let x: Vec<f32> = (0..n * cin * h * w)
                .map(|i| ((i * 37 % 29) as f32 - 14.0) * 0.11 + (i as f32 * 0.003))
                .collect();
            let per = if depthwise { 1 } else { cin };
            let kernel: Vec<f32> =
                (0..cout * k[0] * k[1] * per).map(|i| ((i * 13 % 11) as f32 - 5.0) * 0.07).collect();
            let bias: Vec<f32> = (0..cout).map(|i| i as f32 * 0.5 - 0.4).collect();
            let xt = Tensor::from_shape(&[n, cin, h, w], &x).unwrap();
            let (op, want) = if depthwise {
                // 1HWC is OHWI with O = 1 per group and the groups on I (as the graph wires it).
                let op = DirectConv::depthwise(&kernel, k, cin, bias.clone(), stride, padding).unwrap();
                (op, tracts(&xt, &kernel, [1, k[0], k[1], cin], cin, cin, &bias, stride, padding))
            } else {
                let op = DirectConv::dense(&kernel, k, cin, cout, bias.clone(), stride, padding).unwrap();
                (op, tracts(&xt, &kernel, [cout, k[0], k[1], cin], 1, cout, &bias, stride, padding))
            };
            let fact = op.output_facts(&[&f32::fact([n, cin, h, w])]).unwrap();
            let ours = op.eval_out_of_plan(tvec!(xt.clone().into_tvalue())).unwrap().unwrap().remove(0);
            let what = format!("{n}×{cin}×{h}×{w} → {cout}, k {k:?} stride {stride:?} {padding:?}");
            assert_eq!(ours.shape(), want.shape(), "{what}");
            assert_eq!(fact[0].shape.as_concrete().unwrap(), want.shape(), "{what}");
            let (a, b) =
                (ours.to_plain_array_view::<f32>().unwrap(), want.to_plain_array_view::<f32>().unwrap());
            for (i, (p, q)) in a.iter().zip(b.iter()).enumerate() {
                // Rounding of a sum of ≤ 76 terms of magnitude ≤ ~3.
                assert!((p - q).abs() <= 2e-5 * (1.0 + q.abs()), "{what} element {i}: {p} vs {q}");
            }
            assert!(a.iter().any(|v| *v != 0.0), "{what}");
        }
    }

    #[test]
    fn matches_tracts_depthwise_convolution() {
        // The models' shapes (3×3, stride 1 and 2, SAME, even sides down to 3×3), odd
        // sides, VALID, a 5×5 kernel, unequal strides and kernel sides, stride 3, a plane of
        // one pixel, two images.
        check(&[
            (1, 4, 0, [3, 3], 16, 16, [1, 1], Padding::Same),
            (1, 3, 0, [3, 3], 12, 12, [2, 2], Padding::Same),
            (1, 5, 0, [3, 3], 3, 3, [1, 1], Padding::Same),
            (1, 2, 0, [3, 3], 7, 9, [2, 2], Padding::Same),
            (1, 2, 0, [3, 3], 7, 9, [1, 1], Padding::Valid),
            (1, 2, 0, [3, 3], 8, 7, [2, 2], Padding::Valid),
            (1, 3, 0, [5, 5], 11, 10, [2, 2], Padding::Same),
            (1, 2, 0, [3, 3], 9, 8, [1, 2], Padding::Same),
            (1, 2, 0, [3, 3], 10, 11, [3, 3], Padding::Same),
            (1, 2, 0, [2, 4], 10, 13, [2, 3], Padding::Valid),
            (1, 2, 0, [3, 3], 1, 1, [1, 1], Padding::Same),
            (2, 3, 0, [3, 3], 6, 5, [2, 2], Padding::Same),
        ]);
    }

    #[test]
    fn matches_tracts_dense_convolution() {
        // The models' first convolutions (3 → 16, 3×3 stride 2; 3 → 24, 5×5 stride 2, on
        // smaller images), output channels not a multiple of the block of four, a single
        // output channel, odd sides, VALID, stride 1, two images.
        check(&[
            (1, 3, 16, [3, 3], 20, 20, [2, 2], Padding::Same),
            (1, 3, 24, [5, 5], 16, 16, [2, 2], Padding::Same),
            (1, 3, 6, [3, 3], 9, 11, [2, 2], Padding::Same),
            (1, 2, 1, [3, 3], 7, 7, [1, 1], Padding::Same),
            (1, 3, 5, [3, 3], 10, 9, [1, 1], Padding::Valid),
            (2, 3, 4, [5, 5], 13, 12, [2, 2], Padding::Same),
        ]);
    }

    #[test]
    fn the_dispatched_loop_gives_the_baseline_bits() {
        let (cin, h, w) = (3usize, 13usize, 21usize);
        let x: Vec<f32> = (0..cin * h * w).map(|i| ((i * 7 % 19) as f32 - 9.0) * 0.13).collect();
        let weights = |n: usize| (0..n).map(|i| ((i * 5 % 7) as f32 - 3.0) * 0.21).collect::<Vec<f32>>();
        let depthwise = DirectConv::depthwise(
            &weights(9 * cin),
            [3, 3],
            cin,
            vec![0.1, -0.2, 0.3],
            [2, 2],
            Padding::Same,
        )
        .unwrap();
        let dense =
            DirectConv::dense(&weights(6 * 9 * cin), [3, 3], cin, 6, vec![0.2; 6], [2, 2], Padding::Same)
                .unwrap();
        for op in [depthwise, dense] {
            let [oh, ow] = op.out_shape(h, w);
            let run = || {
                let mut out = vec![0.0f32; op.cout * oh * ow];
                op.convolve(&x, 1, h, w, &mut out);
                out.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            let dispatched = run();
            crate::simd::BASELINE_ONLY.store(true, std::sync::atomic::Ordering::Relaxed);
            let base = run();
            crate::simd::BASELINE_ONLY.store(false, std::sync::atomic::Ordering::Relaxed);
            assert_eq!(dispatched, base, "{} groups", op.groups);
        }
    }

    #[test]
    fn a_kernel_that_does_not_fit_the_channels_is_an_error() {
        let same = Padding::Same;
        assert!(DirectConv::depthwise(&[0.0; 8], [3, 3], 1, vec![0.0], [1, 1], same).is_err());
        assert!(DirectConv::depthwise(&[0.0; 9], [3, 3], 1, vec![], [1, 1], same).is_err());
        assert!(DirectConv::dense(&[0.0; 27], [3, 3], 3, 2, vec![0.0; 2], [1, 1], same).is_err());
        assert!(DirectConv::depthwise(&[0.0; 9], [3, 3], 1, vec![0.0], [0, 1], same).is_err());
        let op = DirectConv::depthwise(&[0.0; 9], [3, 3], 1, vec![0.0], [1, 1], same).unwrap();
        let x = Tensor::from_shape(&[1, 2, 3, 3], &[1.0f32; 18]).unwrap();
        assert!(op.eval_out_of_plan(tvec!(x.into_tvalue())).is_err());
    }
}
