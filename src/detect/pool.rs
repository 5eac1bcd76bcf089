//! MAX_POOL_2D with a 2×2 window at stride 2 on an NCHW tensor: the only pooling the two
//! MediaPipe models use (the stride-2 blocks' residual branch).
//!
//! Why our own op: tract-core 0.23's `MaxPool` has a vector path for 2×2 windows at
//! stride 1 only; at stride 2 on NCHW it walks every output cell with a bounds test per
//! tap, ~0.7–0.9 ms per network here (the per-op profile in [`super::graph`]'s module
//! docs). Here each output row is the element-wise maximum of two input rows' adjacent
//! pairs, a loop the compiler vectorises. Every value taken is one of the window's, so
//! the output is exactly tract's (max is exact), which the tests check.
//!
//! Padding as TFLite defines it (TF `max_pool2d` docs): VALID drops a last odd row or
//! column; SAME keeps it (output `⌈n/2⌉`), its window holding the one in-bounds row or
//! column (the padding after it counts as −∞).

use super::graph::eval_f32;
use super::tflite::Padding;
use tract_core::internal::*;

/// 2×2 max pool at stride 2 of a rank-4 NCHW f32 tensor (module docs).
#[derive(Clone, Debug, Hash, PartialEq, Eq)]
pub struct MaxPool2x2 {
    pub same: bool,
}

impl MaxPool2x2 {
    pub fn new(padding: Padding) -> Self {
        MaxPool2x2 { same: padding == Padding::Same }
    }

    /// Output length of a side of `n` input cells (module docs).
    fn out_len(&self, n: usize) -> usize {
        if self.same {
            n.div_ceil(2)
        } else {
            n / 2
        }
    }

    /// The pool of `src` (`planes` planes of `h`×`w`) into `out` (`planes` of `oh`×`ow`).
    fn pool(&self, src: &[f32], planes: usize, h: usize, w: usize, out: &mut [f32]) {
        let (oh, ow) = (self.out_len(h), self.out_len(w));
        // Output columns whose window is two in-bounds columns: all but a SAME odd last.
        let pairs = w / 2;
        for p in 0..planes {
            let plane = &src[p * h * w..][..h * w];
            for (y, o) in out[p * oh * ow..][..oh * ow].chunks_exact_mut(ow).enumerate() {
                let r0 = &plane[2 * y * w..][..w];
                // A SAME odd last row's window is that row alone.
                let r1 = if 2 * y + 1 < h { &plane[(2 * y + 1) * w..][..w] } else { r0 };
                let (full, rest) = o.split_at_mut(pairs.min(ow));
                for ((o, a), b) in full.iter_mut().zip(r0.chunks_exact(2)).zip(r1.chunks_exact(2)) {
                    *o = a[0].max(a[1]).max(b[0].max(b[1]));
                }
                if let Some(o) = rest.first_mut() {
                    *o = r0[w - 1].max(r1[w - 1]);
                }
            }
        }
    }
}

impl Op for MaxPool2x2 {
    fn name(&self) -> StaticName {
        "MaxPool2x2".into()
    }

    op_as_typed_op!();
}

impl EvalOp for MaxPool2x2 {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let shape = input.shape();
        ensure!(shape.len() == 4, "MaxPool2x2 needs an NCHW tensor, got shape {shape:?}");
        let (n, c, h, w) = (shape[0], shape[1], shape[2], shape[3]);
        let (oh, ow) = (self.out_len(h), self.out_len(w));
        eval_f32(&input, &[n, c, oh, ow], |src, out| self.pool(src, n * c, h, w, out))
    }
}

impl TypedOp for MaxPool2x2 {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let fact = inputs[0];
        ensure!(fact.datum_type == f32::datum_type(), "MaxPool2x2 on {:?}", fact.datum_type);
        let shape = fact.shape.as_concrete().ok_or_else(|| format_err!("MaxPool2x2 needs a fixed shape"))?;
        ensure!(shape.len() == 4, "MaxPool2x2 needs an NCHW tensor, got shape {shape:?}");
        let out = [shape[0], shape[1], self.out_len(shape[2]), self.out_len(shape[3])];
        Ok(tvec!(f32::fact(out)))
    }

    as_op!();
}

#[cfg(test)]
mod tests {
    use super::*;
    use tract_core::ops::cnn::{MaxPool, PaddingSpec, PoolSpec};
    use tract_core::ops::nn::DataFormat;

    /// tract's own MaxPool (2×2, stride 2, NCHW) on `x`.
    fn tracts(x: &Tensor, padding: Padding) -> Tensor {
        let c = x.shape()[1];
        let op = MaxPool {
            pool_spec: PoolSpec {
                data_format: DataFormat::NCHW,
                kernel_shape: tvec!(2, 2),
                padding: match padding {
                    Padding::Same => PaddingSpec::SameUpper,
                    Padding::Valid => PaddingSpec::Valid,
                },
                dilations: Some(tvec!(1, 1)),
                strides: Some(tvec!(2, 2)),
                input_channels: c,
                output_channels: c,
            },
            with_index_outputs: None,
        };
        op.eval_out_of_plan(tvec!(x.clone().into_tvalue())).unwrap().unwrap().remove(0).into_tensor()
    }

    #[test]
    fn matches_tracts_max_pool_bit_for_bit() {
        // Even and odd sides, both paddings, several planes, negative values (the
        // padding must not act as a zero).
        for (c, h, w) in [(3usize, 4usize, 6usize), (2, 5, 7), (1, 1, 1), (4, 7, 2), (2, 2, 9)] {
            let data: Vec<f32> =
                (0..c * h * w).map(|i| ((i * 37 % 23) as f32 - 15.0) * 0.25 + (i as f32 * 0.01)).collect();
            let x = Tensor::from_shape(&[1, c, h, w], &data).unwrap();
            for padding in [Padding::Same, Padding::Valid] {
                if padding == Padding::Valid && (h < 2 || w < 2) {
                    continue;
                }
                let op = MaxPool2x2::new(padding);
                let fact = op.output_facts(&[&f32::fact([1, c, h, w])]).unwrap();
                let ours = op.eval_out_of_plan(tvec!(x.clone().into_tvalue())).unwrap().unwrap();
                let want = tracts(&x, padding);
                assert_eq!(ours[0].shape(), want.shape(), "{c}×{h}×{w} {padding:?}");
                assert_eq!(fact[0].shape.as_concrete().unwrap(), want.shape(), "{c}×{h}×{w} {padding:?}");
                let (a, b) = (
                    ours[0].to_plain_array_view::<f32>().unwrap(),
                    want.to_plain_array_view::<f32>().unwrap(),
                );
                assert!(
                    a.iter().zip(b.iter()).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{c}×{h}×{w} {padding:?}"
                );
            }
        }
    }
}
