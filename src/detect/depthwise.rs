//! DEPTHWISE_CONV_2D (multiplier 1, no dilation) on an NCHW tensor, with its kernel and
//! bias held by the op: every depthwise convolution of the two MediaPipe models (3×3, at
//! stride 1 or 2, SAME; 33 per mesh run).
//!
//! Why our own op: tract-core 0.23 computes a depthwise convolution zone by zone, and
//! only the zone whose taps are all inside the input runs its vector kernel; the border
//! zones (a 1-pixel frame at 3×3 SAME) go through a generic walk with a bounds test per
//! tap. On these nets the planes are small (most are 16×16 or less, where the frame is
//! a quarter to nine tenths of the outputs), so that walk and its zone scanner were
//! ~8.7 % of a face fit (perf), more than the vector kernel's share of the same work.
//! Here each plane is first copied into a zero-bordered buffer, with its columns split
//! by phase of the stride (column `x·s + dx` of the padded plane is entry `x + dx / s`
//! of phase `dx mod s`), so that every tap of every output is a read at a unit-stride
//! offset: each output row is `bias + Σ w[dy][dx] · phase row` over the kernel, a loop
//! the compiler vectorises ([`crate::simd::wide`]), with no border case at all.
//!
//! Padding as TFLite defines it (TF `conv2d` docs): SAME gives `⌈n/s⌉` outputs with
//! `max((out − 1)·s + k − n, 0)` zeros split with the odd one after (tract's
//! `SameUpper`); VALID gives `(n − k)/s + 1` and no zeros. Sums run in the order
//! bias, then the taps row by row; tract's kernels sum in their own order, so the two
//! agree to rounding (the tests bound it), not bit for bit.

use super::tflite::Padding;
use crate::simd::wide;
use tract_core::internal::*;

/// A depthwise convolution of a rank-4 NCHW f32 tensor (module docs).
#[derive(Clone, Debug)]
pub struct Depthwise {
    /// Channels.
    pub c: usize,
    /// Kernel rows and columns.
    pub k: [usize; 2],
    /// Strides along H and W.
    pub stride: [usize; 2],
    pub same: bool,
    /// `kernel[(ch · kh + dy) · kw + dx]`.
    pub kernel: Vec<f32>,
    pub bias: Vec<f32>,
}

/// Equal when every field is, the weights compared as bits (an equivalence, which tract's
/// op identity needs; `f32`'s `==` is not one, because of NaN).
impl PartialEq for Depthwise {
    fn eq(&self, other: &Self) -> bool {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (self.c, self.k, self.stride, self.same) == (other.c, other.k, other.stride, other.same)
            && bits(&self.kernel) == bits(&other.kernel)
            && bits(&self.bias) == bits(&other.bias)
    }
}

impl Eq for Depthwise {}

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

impl Depthwise {
    /// From a TFLite `1HWC` kernel (`[1, kh, kw, c]`, flattened) and `c` biases.
    pub fn from_tflite(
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
        ensure!(bias.len() == c, "depthwise bias of {} values for {c} channels", bias.len());
        ensure!(stride[0] > 0 && stride[1] > 0, "depthwise stride {stride:?}");
        let mut kernel = vec![0.0; kernel_1hwc.len()];
        for (i, v) in kernel_1hwc.iter().enumerate() {
            // 1HWC index (dy · kw + dx) · c + ch → ours (ch · kh + dy) · kw + dx.
            let (tap, ch) = (i / c, i % c);
            kernel[ch * k[0] * k[1] + tap] = *v;
        }
        Ok(Depthwise { c, k, stride, same: padding == Padding::Same, kernel, bias })
    }

    /// Output sides for an `h`×`w` input.
    fn out_shape(&self, h: usize, w: usize) -> [usize; 2] {
        [axis(h, self.k[0], self.stride[0], self.same).0, axis(w, self.k[1], self.stride[1], self.same).0]
    }

    /// The convolution of `src` (`planes` planes of `h`×`w`, plane p of channel p mod c)
    /// into `out` (planes of the output shape).
    fn convolve(&self, src: &[f32], planes: usize, h: usize, w: usize, out: &mut [f32]) {
        let [kh, kw] = self.k;
        let [sh, sw] = self.stride;
        let (oh, top) = axis(h, kh, sh, self.same);
        let (ow, left) = axis(w, kw, sw, self.same);
        if oh == 0 || ow == 0 {
            return;
        }
        // The padded plane: every row and column a tap of an output can read.
        let ph = (oh - 1) * sh + kh;
        let pw = (ow - 1) * sw + kw;
        // Phase q holds padded columns q, q + sw, …: `qw` entries each (the longest).
        let qw = pw.div_ceil(sw);
        let mut padded = vec![0.0f32; sw * ph * qw + LANES];
        // Where tap (dy, dx) of output row 0 starts in `padded`; row y adds `y · sh · qw`.
        let taps_at: Vec<usize> =
            (0..kh * kw).map(|t| ((t % kw % sw) * ph + t / kw) * qw + t % kw / sw).collect();
        for p in 0..planes {
            let plane = &src[p * h * w..][..h * w];
            // Rows and columns outside the input stay zero from the last plane too: the
            // same input rows and columns are written for every plane.
            for (y, row) in plane.chunks_exact(w).enumerate().take(ph.saturating_sub(top)) {
                let py = y + top;
                if sw == 1 {
                    let n = w.min(pw - left);
                    padded[py * qw + left..][..n].copy_from_slice(&row[..n]);
                    continue;
                }
                if sw == 2 {
                    // Input column x is padded column x + left: of phase (x + left) mod 2,
                    // entry (x + left) / 2. Pairs (x, x + 1) from x = 0 go to the two phases
                    // at entries a0 + i and b0 + i (entries past the padded width, which no
                    // tap reads, may be dropped).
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
                for q in 0..sw {
                    // Input columns x ≡ q − left (mod sw) land in phase q, one entry apart
                    // (entries past the padded width are never read).
                    let x0 = (q + sw - left % sw) % sw;
                    let dst = &mut padded[(q * ph + py) * qw..][..qw];
                    let from = row.iter().skip(x0).step_by(sw);
                    for (d, v) in dst.iter_mut().skip((x0 + left) / sw).zip(from) {
                        *d = *v;
                    }
                }
            }
            let ch = p % self.c;
            let taps = &self.kernel[ch * kh * kw..][..kh * kw];
            let bias = self.bias[ch];
            let dst = &mut out[p * oh * ow..][..oh * ow];
            wide(
                #[inline(always)]
                || {
                    for (y, o) in dst.chunks_exact_mut(ow).enumerate() {
                        let base = y * sh * qw;
                        convolve_row(o, &padded, base, &taps_at, taps, bias);
                    }
                },
            );
        }
    }
}

/// Lanes of [`convolve_row`]'s accumulators: one AVX register.
const LANES: usize = 8;

/// One output row: `o[x] = bias + Σ_t taps[t] · padded[base + at[t] + x]` (the
/// convolution, module docs), LANES outputs at a time held in registers across the taps.
/// A last partial group is computed whole and only its outputs kept: `padded` has LANES
/// values of slack after its last row, so its reads stay in bounds.
#[inline(always)]
fn convolve_row(o: &mut [f32], padded: &[f32], base: usize, at: &[usize], taps: &[f32], bias: f32) {
    for (x, o) in (0..o.len()).step_by(LANES).zip(o.chunks_mut(LANES)) {
        let mut acc = [bias; LANES];
        for (&a, &t) in at.iter().zip(taps) {
            let r: &[f32; LANES] = padded[base + a + x..][..LANES].try_into().expect("LANES values");
            for j in 0..LANES {
                acc[j] += t * r[j];
            }
        }
        match <&mut [f32; LANES]>::try_from(&mut *o) {
            Ok(o) => *o = acc,
            // Element by element: a copy of a run of unknown length is a `memcpy` call.
            Err(_) => o.iter_mut().zip(acc).for_each(|(o, a)| *o = a),
        }
    }
}

impl Op for Depthwise {
    fn name(&self) -> StaticName {
        "Depthwise".into()
    }

    op_as_typed_op!();
}

impl EvalOp for Depthwise {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let shape = input.shape();
        ensure!(
            shape.len() == 4 && shape[1] == self.c,
            "Depthwise of {} channels on shape {shape:?}",
            self.c
        );
        let (n, h, w) = (shape[0], shape[2], shape[3]);
        let [oh, ow] = self.out_shape(h, w);
        super::graph::eval_f32(&input, &[n, self.c, oh, ow], |src, out| {
            self.convolve(src, n * self.c, h, w, out)
        })
    }
}

impl TypedOp for Depthwise {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let fact = inputs[0];
        ensure!(fact.datum_type == f32::datum_type(), "Depthwise on {:?}", fact.datum_type);
        let shape = fact.shape.as_concrete().ok_or_else(|| format_err!("Depthwise needs a fixed shape"))?;
        ensure!(
            shape.len() == 4 && shape[1] == self.c,
            "Depthwise of {} channels on shape {shape:?}",
            self.c
        );
        let [oh, ow] = self.out_shape(shape[2], shape[3]);
        Ok(tvec!(f32::fact([shape[0], self.c, oh, ow])))
    }

    as_op!();
}

#[cfg(test)]
mod tests {
    use super::*;
    use tract_core::ops::cnn::{Conv, KernelFormat, PaddingSpec, PoolSpec};
    use tract_core::ops::nn::DataFormat;

    /// tract's own depthwise `Conv` (NCHW, OHWI kernel, group = c) on `x`, in a typed
    /// model optimised as the graph's are.
    fn tracts(
        x: &Tensor,
        kernel_1hwc: &[f32],
        bias: &[f32],
        k: [usize; 2],
        stride: [usize; 2],
        padding: Padding,
    ) -> Tensor {
        let c = x.shape()[1];
        let mut model = TypedModel::default();
        let src = model.add_source("x", f32::fact(x.shape())).unwrap();
        // 1HWC is OHWI with O = 1 per group and the groups on I (as the graph wires it).
        let wk = model.add_const("k", Tensor::from_shape(&[1, k[0], k[1], c], kernel_1hwc).unwrap()).unwrap();
        let wb = model.add_const("b", Tensor::from_shape(&[c], bias).unwrap()).unwrap();
        let conv = Conv {
            pool_spec: PoolSpec {
                data_format: DataFormat::NCHW,
                kernel_shape: tvec!(k[0], k[1]),
                padding: match padding {
                    Padding::Same => PaddingSpec::SameUpper,
                    Padding::Valid => PaddingSpec::Valid,
                },
                dilations: Some(tvec!(1, 1)),
                strides: Some(tvec!(stride[0], stride[1])),
                input_channels: c,
                output_channels: c,
            },
            kernel_fmt: KernelFormat::OHWI,
            group: c,
            q_params: None,
        };
        let y = model.wire_node("conv", conv, &[src, wk, wb]).unwrap();
        model.select_output_outlets(&y).unwrap();
        let plan = model.into_optimized().unwrap().into_runnable().unwrap();
        plan.run(tvec!(x.clone().into_tvalue())).unwrap().remove(0).into_tensor()
    }

    #[test]
    fn matches_tracts_depthwise_convolution() {
        // The models' shapes (3×3, stride 1 and 2, SAME, even sides down to 3×3), odd
        // sides, VALID, a 5×5 kernel, unequal strides and kernel sides, stride 3, a plane of
        // one pixel, two images.
        // (images, channels, kernel, h, w, stride, padding)
        type Case = (usize, usize, [usize; 2], usize, usize, [usize; 2], Padding);
        let cases: &[Case] = &[
            (1, 4, [3, 3], 16, 16, [1, 1], Padding::Same),
            (1, 3, [3, 3], 12, 12, [2, 2], Padding::Same),
            (1, 5, [3, 3], 3, 3, [1, 1], Padding::Same),
            (1, 2, [3, 3], 7, 9, [2, 2], Padding::Same),
            (1, 2, [3, 3], 7, 9, [1, 1], Padding::Valid),
            (1, 2, [3, 3], 8, 7, [2, 2], Padding::Valid),
            (1, 3, [5, 5], 11, 10, [2, 2], Padding::Same),
            (1, 2, [3, 3], 9, 8, [1, 2], Padding::Same),
            (1, 2, [3, 3], 10, 11, [3, 3], Padding::Same),
            (1, 2, [2, 4], 10, 13, [2, 3], Padding::Valid),
            (1, 2, [3, 3], 1, 1, [1, 1], Padding::Same),
            (2, 3, [3, 3], 6, 5, [2, 2], Padding::Same),
        ];
        for &(n, c, k, h, w, stride, padding) in cases {
            let len = n * c * h * w;
            let x: Vec<f32> =
                (0..len).map(|i| ((i * 37 % 29) as f32 - 14.0) * 0.11 + (i as f32 * 0.003)).collect();
            let kernel: Vec<f32> =
                (0..k[0] * k[1] * c).map(|i| ((i * 13 % 11) as f32 - 5.0) * 0.07).collect();
            let bias: Vec<f32> = (0..c).map(|i| i as f32 * 0.5 - 0.4).collect();
            let xt = Tensor::from_shape(&[n, c, h, w], &x).unwrap();
            let op = Depthwise::from_tflite(&kernel, k, c, bias.clone(), stride, padding).unwrap();
            let fact = op.output_facts(&[&f32::fact([n, c, h, w])]).unwrap();
            let ours = op.eval_out_of_plan(tvec!(xt.clone().into_tvalue())).unwrap().unwrap().remove(0);
            let want = tracts(&xt, &kernel, &bias, k, stride, padding);
            let what = format!("{n}×{c}×{h}×{w} k {k:?} stride {stride:?} {padding:?}");
            assert_eq!(ours.shape(), want.shape(), "{what}");
            assert_eq!(fact[0].shape.as_concrete().unwrap(), want.shape(), "{what}");
            let (a, b) =
                (ours.to_plain_array_view::<f32>().unwrap(), want.to_plain_array_view::<f32>().unwrap());
            for (i, (p, q)) in a.iter().zip(b.iter()).enumerate() {
                // Rounding of a sum of ≤ 26 terms of magnitude ≤ ~3.
                assert!((p - q).abs() <= 1e-5 * (1.0 + q.abs()), "{what} element {i}: {p} vs {q}");
            }
            assert!(a.iter().any(|v| *v != 0.0), "{what}");
        }
    }

    #[test]
    fn the_dispatched_loop_gives_the_baseline_bits() {
        let (c, h, w) = (3usize, 13usize, 21usize);
        let x: Vec<f32> = (0..c * h * w).map(|i| ((i * 7 % 19) as f32 - 9.0) * 0.13).collect();
        let kernel: Vec<f32> = (0..9 * c).map(|i| ((i * 5 % 7) as f32 - 3.0) * 0.21).collect();
        let op =
            Depthwise::from_tflite(&kernel, [3, 3], c, vec![0.1, -0.2, 0.3], [2, 2], Padding::Same).unwrap();
        let [oh, ow] = op.out_shape(h, w);
        let run = || {
            let mut out = vec![0.0f32; c * oh * ow];
            op.convolve(&x, c, h, w, &mut out);
            out.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        let dispatched = run();
        crate::simd::BASELINE_ONLY.store(true, std::sync::atomic::Ordering::Relaxed);
        let base = run();
        crate::simd::BASELINE_ONLY.store(false, std::sync::atomic::Ordering::Relaxed);
        assert_eq!(dispatched, base);
    }

    #[test]
    fn a_kernel_that_does_not_fit_the_channels_is_an_error() {
        assert!(Depthwise::from_tflite(&[0.0; 8], [3, 3], 1, vec![0.0], [1, 1], Padding::Same).is_err());
        assert!(Depthwise::from_tflite(&[0.0; 9], [3, 3], 1, vec![], [1, 1], Padding::Same).is_err());
        let op = Depthwise::from_tflite(&[0.0; 9], [3, 3], 1, vec![0.0], [1, 1], Padding::Same).unwrap();
        let x = Tensor::from_shape(&[1, 2, 3, 3], &[1.0f32; 18]).unwrap();
        assert!(op.eval_out_of_plan(tvec!(x.into_tvalue())).is_err());
    }
}
