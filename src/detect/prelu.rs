//! PRELU with one constant slope per channel, as one element-wise pass.
//!
//! TFLite defines PRELU(x) = max(x, 0) + α · min(x, 0). Built from tract's binary ops
//! that is four element-wise passes, and the first deep-copies `x` whenever `x` has a
//! second consumer (every block's output feeds its convolution and its residual add):
//! per face fit, 34 M of 198 M instructions (callgrind) and ~18 MB of tensor copies.
//! Here it is `x` where `x > 0`, else `α x`: the same values (for x > 0 the composition
//! adds α · 0 = 0 to x; for x < 0 it adds α x to 0; both exact), read once, written once,
//! in place when the op is its input's only reader (tract hands over the buffer then).
//!
//! Layout as the graph holds it ([`super::graph`]): channels on axis 1 of a rank-4
//! (NCHW) tensor, so one slope covers a run of H·W values; on other ranks the channels
//! are the last axis.

use tract_core::internal::*;

/// PRELU of an f32 tensor with `alpha[c]` for channel c (module docs).
#[derive(Clone, Debug)]
pub struct Prelu {
    pub alpha: Vec<f32>,
}

/// Equal when the slopes are the same bits (an equivalence, which tract's op identity
/// needs; `f32`'s `==` is not one, because of NaN).
impl PartialEq for Prelu {
    fn eq(&self, other: &Self) -> bool {
        self.alpha.len() == other.alpha.len()
            && self.alpha.iter().zip(&other.alpha).all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

impl Eq for Prelu {}

impl Prelu {
    /// Channels and the run of values that share one slope, for a tensor of `shape`.
    pub(super) fn layout(shape: &[usize]) -> (usize, usize) {
        match shape.len() {
            4 => (shape[1], shape[2] * shape[3]),
            _ => (*shape.last().unwrap_or(&1), 1),
        }
    }

    /// PRELU of `x` in place, `run` values a slope.
    fn apply(&self, x: &mut [f32], run: usize) {
        let c = self.alpha.len();
        for (k, x) in x.chunks_mut(run).enumerate() {
            let a = self.alpha[k % c];
            for x in x {
                // PRELU (TFLite definition, module docs).
                *x = if *x > 0.0 { *x } else { a * *x };
            }
        }
    }
}

impl Op for Prelu {
    fn name(&self) -> StaticName {
        "Prelu".into()
    }

    op_as_typed_op!();
}

impl EvalOp for Prelu {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let shape = input.shape().to_vec();
        let (c, run) = Self::layout(&shape);
        ensure!(
            c == self.alpha.len(),
            "PRELU: {} slopes for {c} channels (shape {shape:?})",
            self.alpha.len()
        );
        // In place: the input's buffer when this op is its only reader, else a copy.
        let mut t = input.into_tensor();
        {
            let mut data = t.try_as_plain_ram_mut()?;
            let x = data.as_slice_mut::<f32>()?;
            crate::simd::wide(
                #[inline(always)]
                || self.apply(x, run.max(1)),
            );
        }
        Ok(tvec!(t.into_tvalue()))
    }
}

impl TypedOp for Prelu {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let fact = inputs[0];
        ensure!(fact.datum_type == f32::datum_type(), "PRELU on {:?}", fact.datum_type);
        Ok(tvec!(fact.without_value()))
    }

    as_op!();
}

#[cfg(test)]
mod tests {
    use super::*;
    use tract_core::ops::math;

    /// The four-op composition `max(x, 0) + α · min(x, 0)` on tract's ops, α broadcast
    /// over `x`'s shape, evaluated op by op.
    fn composed(x: &Tensor, alpha: &Tensor) -> Tensor {
        let zero = tensor0(0.0f32).broadcast_scalar_to_shape(x.shape()).unwrap();
        let bin = |op: Box<dyn TypedOp>, a: &Tensor, b: &Tensor| -> Tensor {
            op.as_op()
                .eval_out_of_plan(tvec!(a.clone().into_tvalue(), b.clone().into_tvalue()))
                .unwrap()
                .unwrap()
                .remove(0)
                .into_tensor()
        };
        let pos = bin(Box::new(math::max()), x, &zero);
        let neg = bin(Box::new(math::min()), x, &zero);
        let scaled = bin(Box::new(math::mul()), &neg, alpha);
        bin(Box::new(math::add()), &pos, &scaled)
    }

    #[test]
    fn one_pass_equals_the_four_op_composition() {
        // NCHW rank 4 and channels-last rank 2; slopes negative, zero, in (0, 1) and > 1.
        for shape in [vec![1usize, 4, 3, 5], vec![6, 4]] {
            let n: usize = shape.iter().product();
            let x: Vec<f32> = (0..n).map(|i| ((i * 29 % 17) as f32 - 8.0) * 0.37).collect();
            let alpha = vec![-0.5f32, 0.0, 0.25, 1.75];
            let (c, run) = Prelu::layout(&shape);
            assert_eq!(c, 4);
            let full: Vec<f32> = (0..n).map(|j| alpha[j / run % c]).collect();
            let xt = Tensor::from_shape(&shape, &x).unwrap();
            let want = composed(&xt, &Tensor::from_shape(&shape, &full).unwrap());
            let op = Prelu { alpha: alpha.clone() };
            let got = op.eval_out_of_plan(tvec!(xt.clone().into_tvalue())).unwrap().unwrap().remove(0);
            assert_eq!(got.shape(), want.shape());
            let (g, w) =
                (got.to_plain_array_view::<f32>().unwrap(), want.to_plain_array_view::<f32>().unwrap());
            // Equal values (a zero may differ in sign only: −0 == 0).
            for (i, (g, w)) in g.iter().zip(w.iter()).enumerate() {
                assert!(g == w, "{shape:?} element {i}: {g} vs {w}");
            }
            assert!(x.iter().any(|&v| v < 0.0) && x.iter().any(|&v| v > 0.0));
        }
    }

    #[test]
    fn a_slope_count_that_does_not_match_the_channels_is_an_error() {
        let op = Prelu { alpha: vec![0.1, 0.2] };
        let x = Tensor::from_shape(&[1, 3, 2, 2], &[1.0f32; 12]).unwrap();
        assert!(op.eval_out_of_plan(tvec!(x.into_tvalue())).is_err());
    }
}
