//! Builds a parsed TFLite model ([`super::tflite`]) into a `tract-core` typed graph and
//! optimises it for running.
//!
//! Why this route (issue 8): stock `tract-tflite` loads neither MediaPipe face model — it
//! has no DEQUANTIZE and no PRELU, and its op registry is private — and rewriting the
//! flatbuffer would mean re-serialising the whole model. The models use only ten ops,
//! each of which is a `tract-core` op or a two-op composition, so the importer is short
//! and runs on tract's maintained, optimised kernels:
//!
//! | TFLite | tract-core |
//! | --- | --- |
//! | DEQUANTIZE (fp16 weights) | folded at load: the f16 constant becomes an f32 constant |
//! | CONV_2D (OHWI kernel) | `cnn::Conv`, NCHW, `KernelFormat::OHWI`, group 1; on a ≤ 4-channel input (the image) our [`super::direct::DirectConv`] |
//! | DEPTHWISE_CONV_2D (1HWC kernel) | multiplier 1, no dilation (all the models have): our [`super::direct::DirectConv`]; else `cnn::Conv`, NCHW, OHWI, group = C |
//! | MAX_POOL_2D | 2×2 at stride 2 (all the models have): our [`super::pool::MaxPool2x2`]; else `cnn::MaxPool`, NCHW |
//! | PAD | `array::Pad`, constant 0 |
//! | PRELU | one slope per channel (both models): our one-pass [`super::prelu::Prelu`]; else `max(x, 0) + α · min(x, 0)` |
//! | RELU / fused RELU, RELU6 | `max(x, 0)` (and `min(·, 6)`) |
//! | ADD, CONCATENATION, RESHAPE, LOGISTIC | `math::add`, `TypedConcat`, `AxisOp::Reshape`, `nn::sigmoid` |
//!
//! TFLite's SAME padding puts the odd pixel after (TF `conv2d` docs), which is tract's
//! `SameUpper`.
//!
//! Layout: TFLite tensors are NHWC; the graph holds every rank-4 tensor as NCHW (the
//! input arrives so, as the crop sampler writes it; rank-4 constants are transposed at
//! load, and a tensor is transposed back before a RESHAPE and at an output). On x86-64,
//! tract 0.23 has an AVX kernel for depthwise convolutions only along W of an NCHW
//! tensor (`depthwise_w_f32`; its channel-last path is a plain loop) and builds its
//! direct convolution only for NCHW. Measured per mesh pass (one core): depthwise 3.1 →
//! 1.7 ms, matmul packing 1.1 → 0.4 ms; tract's NCHW 2×2 max pool at stride 2 cost ~0.7
//! ms more per net than NHWC's, hence our own pool op ([`super::pool`]). Session 13:
//! our direct convolution for the depthwise and first convolutions ([`super::direct`]),
//! the sampler writing NCHW (no input transpose) and PRELU in place took a face fit from
//! 19.8–21.4 to 17.4–18.7 ms (fastest of 100, in turns); landmarks moved ≤ 0.0008 px.

use super::direct::DirectConv;
use super::pool::MaxPool2x2;
use super::prelu::Prelu;
use super::tflite::{Activation, DType, Model, Op, Padding, Tensor as TfTensor};
use std::collections::HashMap;
use tract_core::internal::*;
use tract_core::ops::array::{Pad, PadMode, TypedConcat};
use tract_core::ops::cnn::{Conv, KernelFormat, MaxPool, PaddingSpec, PoolSpec};
use tract_core::ops::nn::DataFormat;

/// A runnable optimised model with one f32 input of a fixed shape.
pub struct Net {
    plan: Arc<TypedRunnableModel>,
    /// The input shape the model declares (NHWC for an image).
    pub input_shape: Vec<usize>,
    /// The input shape [`Net::run`] takes: `input_shape` with a rank-4 input as NCHW.
    run_shape: Vec<usize>,
}

impl std::fmt::Debug for Net {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Net(input {:?})", self.input_shape)
    }
}

impl Net {
    /// Runs the net on an f32 input laid out as the graph holds it (a rank-4 input as
    /// NCHW, module docs: what [`super::crop::Crop::sample`] gives); returns each output
    /// flattened (in the model's NHWC order).
    pub fn run(&self, input: &[f32]) -> TractResult<Vec<Vec<f32>>> {
        let t = Tensor::from_shape(&self.run_shape, input)?;
        let out = self.plan.run(tvec!(t.into_tvalue()))?;
        out.iter().map(|o| Ok(o.to_plain_array_view::<f32>()?.iter().copied().collect())).collect()
    }
}

/// The eval of our own ops ([`super::pool`], [`super::prelu`]): a new f32 tensor of
/// `shape`, filled by `f` from the f32 data of `input`.
pub(super) fn eval_f32(
    input: &Tensor,
    shape: &[usize],
    f: impl FnOnce(&[f32], &mut [f32]),
) -> TractResult<TVec<TValue>> {
    let mut out = Tensor::zero::<f32>(shape)?;
    {
        let src = input.try_as_plain_ram()?;
        let mut dst = out.try_as_plain_ram_mut()?;
        f(src.as_slice::<f32>()?, dst.as_slice_mut::<f32>()?);
    }
    Ok(tvec!(out.into_tvalue()))
}

/// NHWC axis → NCHW axis of a rank-4 tensor.
const NCHW_AXIS: [usize; 4] = [0, 2, 3, 1];

/// An NHWC tensor transposed to NCHW (other ranks as they are).
fn to_nchw(t: Tensor) -> TractResult<Tensor> {
    if t.rank() != 4 {
        return Ok(t);
    }
    t.permute_axes(&[0, 3, 1, 2])
}

fn f32_data(t: &TfTensor) -> TractResult<Vec<f32>> {
    let n: usize = t.shape.iter().product();
    let vals: Vec<f32> = match t.dtype {
        DType::F32 => t.data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect(),
        DType::F16 => {
            t.data.chunks_exact(2).map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32()).collect()
        }
        d => bail!("tensor '{}' has type {d:?}, expected a float", t.name),
    };
    ensure!(vals.len() == n, "tensor '{}' holds {} values for shape {:?}", t.name, vals.len(), t.shape);
    Ok(vals)
}

fn i32_data(t: &TfTensor) -> TractResult<Vec<i32>> {
    ensure!(t.dtype == DType::I32, "tensor '{}' is {:?}, expected int32", t.name, t.dtype);
    Ok(t.data.chunks_exact(4).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
}

struct Builder<'m> {
    src: &'m Model,
    model: TypedModel,
    /// Wired activations by TFLite tensor index (rank 4 as NCHW, module docs).
    wires: HashMap<usize, OutletId>,
    /// Constant tensors (f32, as the file lays them out) by TFLite tensor index,
    /// including folded DEQUANTIZE outputs.
    consts: HashMap<usize, Tensor>,
}

impl<'m> Builder<'m> {
    fn constant(&mut self, i: usize) -> TractResult<Tensor> {
        if let Some(t) = self.consts.get(&i) {
            return Ok(t.clone());
        }
        let t = &self.src.tensors[i];
        ensure!(!t.data.is_empty(), "tensor '{}' is not a constant", t.name);
        let v = Tensor::from_shape(&t.shape, &f32_data(t)?)?;
        self.consts.insert(i, v.clone());
        Ok(v)
    }

    fn is_const(&self, i: usize) -> bool {
        !self.wires.contains_key(&i) && (self.consts.contains_key(&i) || !self.src.tensors[i].data.is_empty())
    }

    /// The outlet of tensor `i`: an activation already wired, or a constant node (rank 4
    /// transposed to NCHW).
    fn wire(&mut self, i: usize) -> TractResult<OutletId> {
        if let Some(w) = self.wires.get(&i) {
            return Ok(*w);
        }
        let c = to_nchw(self.constant(i)?)?;
        let w = self.model.add_const(format!("const.{i}"), c)?;
        self.wires.insert(i, w);
        Ok(w)
    }

    /// Operand `i` of an element-wise op whose other operand is `x`: a constant of lower
    /// rank than a rank-4 `x` broadcasts against its NHWC shape (trailing axes, NumPy
    /// rules), so it is given leading unit axes and transposed like `x`.
    fn operand(&mut self, name: &str, i: usize, x: OutletId) -> TractResult<OutletId> {
        let rank = self.model.outlet_fact(x)?.rank();
        if !self.is_const(i) || rank != 4 || self.src.tensors[i].shape.len() >= 4 {
            return self.wire(i);
        }
        let c = self.constant(i)?;
        let mut shape = vec![1usize; 4 - c.rank()];
        shape.extend_from_slice(c.shape());
        let c = to_nchw(c.into_shape(&shape)?)?;
        self.model.add_const(format!("{name}.operand"), c)
    }

    /// PRELU's slopes (tensor `i`) for the activation `x`, when they are constant and one
    /// per channel (both models): then the graph uses the one-pass [`Prelu`] op.
    fn prelu_slopes(&mut self, i: usize, x: OutletId) -> TractResult<Option<Vec<f32>>> {
        let Some(shape) = self.model.outlet_fact(x)?.shape.as_concrete().map(|s| s.to_vec()) else {
            return Ok(None);
        };
        if !self.is_const(i) {
            return Ok(None);
        }
        let a: Vec<f32> = self.constant(i)?.to_plain_array_view::<f32>()?.iter().copied().collect();
        Ok((a.len() == Prelu::layout(&shape).0).then_some(a))
    }

    fn scalar(&mut self, name: &str, v: f32) -> TractResult<OutletId> {
        self.model.add_const(name, tensor0(v))
    }

    fn binary(
        &mut self,
        name: &str,
        op: Box<dyn TypedOp>,
        a: OutletId,
        b: OutletId,
    ) -> TractResult<OutletId> {
        Ok(wire_with_rank_broadcast(name, &mut self.model, op, &[a, b])?[0])
    }

    /// `x` back in NHWC order when it is a rank-4 (NCHW) tensor.
    fn transposed_to_nhwc(&mut self, name: &str, x: OutletId) -> TractResult<OutletId> {
        if self.model.outlet_fact(x)?.rank() != 4 {
            return Ok(x);
        }
        Ok(self.model.wire_node(format!("{name}.nhwc"), AxisOp::Move(1, 3), &[x])?[0])
    }

    fn activation(&mut self, name: &str, x: OutletId, act: Activation) -> TractResult<OutletId> {
        match act {
            Activation::None => Ok(x),
            Activation::Relu | Activation::Relu6 => {
                let zero = self.scalar(&format!("{name}.zero"), 0.0)?;
                let y =
                    self.binary(&format!("{name}.relu"), Box::new(tract_core::ops::math::max()), x, zero)?;
                if act == Activation::Relu6 {
                    let six = self.scalar(&format!("{name}.six"), 6.0)?;
                    return self.binary(
                        &format!("{name}.relu6"),
                        Box::new(tract_core::ops::math::min()),
                        y,
                        six,
                    );
                }
                Ok(y)
            }
            Activation::Other(a) => bail!("fused activation {a} is not supported"),
        }
    }

    fn input(&self, op: usize, k: usize) -> TractResult<usize> {
        self.src.operators[op]
            .inputs
            .get(k)
            .copied()
            .flatten()
            .ok_or_else(|| format_err!("operator {op} has no input {k}"))
    }

    fn pool_spec(
        padding: Padding,
        kernel: [usize; 2],
        stride: [usize; 2],
        dilation: [usize; 2],
        cin: usize,
        cout: usize,
    ) -> PoolSpec {
        PoolSpec {
            data_format: DataFormat::NCHW,
            kernel_shape: tvec!(kernel[0], kernel[1]),
            padding: match padding {
                Padding::Same => PaddingSpec::SameUpper,
                Padding::Valid => PaddingSpec::Valid,
            },
            dilations: Some(tvec!(dilation[0], dilation[1])),
            strides: Some(tvec!(stride[0], stride[1])),
            input_channels: cin,
            output_channels: cout,
        }
    }

    fn operator(&mut self, k: usize) -> TractResult<()> {
        let op = self.src.operators[k].op.clone();
        let out = self.src.operators[k].outputs[0];
        let name = format!("op{k}.{}", self.src.tensors[out].name);
        let y = match op {
            Op::Dequantize => {
                // Folded at load (module docs): fp16 weights become f32 constants.
                let i = self.input(k, 0)?;
                let c = self.constant(i)?;
                self.consts.insert(out, c);
                return Ok(());
            }
            Op::Conv2d { padding, stride, dilation, act }
            | Op::DepthwiseConv2d { padding, stride, dilation, act, .. } => {
                let depthwise = matches!(op, Op::DepthwiseConv2d { .. });
                if let Op::DepthwiseConv2d { multiplier, .. } = op {
                    ensure!(multiplier == 1, "depthwise multiplier {multiplier} is not supported");
                }
                let x = self.wire(self.input(k, 0)?)?;
                let w = self.constant(self.input(k, 1)?)?;
                ensure!(w.rank() == 4, "{name}: kernel of rank {}", w.rank());
                let (o, kh, kw, i) = (w.shape()[0], w.shape()[1], w.shape()[2], w.shape()[3]);
                // Depthwise 1HWC is OHWI with O = 1 per group and the groups on I.
                let (cin, cout, group) = if depthwise { (i, i, i) } else { (i, o, 1) };
                let bias = match self.src.operators[k].inputs.get(2).copied().flatten() {
                    Some(b) => self.constant(b)?,
                    None => Tensor::zero::<f32>(&[cout])?,
                };
                // Every depthwise convolution of both models, and a convolution of a thin
                // (≤ 4-channel) input: our direct op (`direct` docs).
                if dilation == [1, 1] && (depthwise || (cin <= 4 && kh * kw > 1)) {
                    let k = w.to_plain_array_view::<f32>()?.iter().copied().collect::<Vec<_>>();
                    let b = bias.to_plain_array_view::<f32>()?.iter().copied().collect();
                    let op = if depthwise {
                        DirectConv::depthwise(&k, [kh, kw], cin, b, stride, padding)?
                    } else {
                        DirectConv::dense(&k, [kh, kw], cin, cout, b, stride, padding)?
                    };
                    let y = self.model.wire_node(&name, op, &[x])?[0];
                    let y = self.activation(&name, y, act)?;
                    self.wires.insert(out, y);
                    return Ok(());
                }
                let wk = self.model.add_const(format!("{name}.kernel"), w)?;
                let wb = self.model.add_const(format!("{name}.bias"), bias)?;
                let conv = Conv {
                    pool_spec: Self::pool_spec(padding, [kh, kw], stride, dilation, cin, cout),
                    kernel_fmt: KernelFormat::OHWI,
                    group,
                    q_params: None,
                };
                let y = self.model.wire_node(&name, conv, &[x, wk, wb])?[0];
                self.activation(&name, y, act)?
            }
            Op::MaxPool2d { padding, stride, filter, act } => {
                let x = self.wire(self.input(k, 0)?)?;
                let y = if filter == [2, 2] && stride == [2, 2] {
                    // Both models' only pool: our vectorised op (`pool` module docs).
                    self.model.wire_node(&name, MaxPool2x2::new(padding), &[x])?[0]
                } else {
                    let c = self.model.outlet_fact(x)?.shape.get(1).cloned().unwrap_or_default();
                    let c = c.to_usize()?;
                    let pool = MaxPool {
                        pool_spec: Self::pool_spec(padding, filter, stride, [1, 1], c, c),
                        with_index_outputs: None,
                    };
                    self.model.wire_node(&name, pool, &[x])?[0]
                };
                self.activation(&name, y, act)?
            }
            Op::Add { act } => {
                let (ia, ib) = (self.input(k, 0)?, self.input(k, 1)?);
                let (a, b) = if self.is_const(ia) {
                    let b = self.wire(ib)?;
                    (self.operand(&name, ia, b)?, b)
                } else {
                    let a = self.wire(ia)?;
                    (a, self.operand(&name, ib, a)?)
                };
                let y = self.binary(&name, Box::new(tract_core::ops::math::add()), a, b)?;
                self.activation(&name, y, act)?
            }
            Op::Concatenation { axis, act } => {
                let ins: Vec<usize> = self.src.operators[k].inputs.iter().flatten().copied().collect();
                let wires = ins.iter().map(|i| self.wire(*i)).collect::<TractResult<Vec<_>>>()?;
                let rank = self.model.outlet_fact(wires[0])?.rank() as i32;
                let axis = if axis < 0 { axis + rank } else { axis };
                ensure!((0..rank).contains(&axis), "{name}: concatenation axis {axis} of rank {rank}");
                let axis = if rank == 4 { NCHW_AXIS[axis as usize] } else { axis as usize };
                let y = self.model.wire_node(&name, TypedConcat { axis }, &wires)?[0];
                self.activation(&name, y, act)?
            }
            Op::Reshape => {
                // A reshape reads values in NHWC order: transposed back first, and a
                // rank-4 result to NCHW again.
                let x = self.wire(self.input(k, 0)?)?;
                let x = self.transposed_to_nhwc(&name, x)?;
                let from: TVec<TDim> = self.model.outlet_fact(x)?.shape.iter().cloned().collect();
                let to: TVec<TDim> = self.src.tensors[out].shape.iter().map(|d| d.to_dim()).collect();
                let y = self.model.wire_node(&name, AxisOp::Reshape(0, from, to.clone()), &[x])?[0];
                if to.len() == 4 {
                    self.model.wire_node(format!("{name}.nchw"), AxisOp::Move(3, 1), &[y])?[0]
                } else {
                    y
                }
            }
            Op::Pad => {
                let x = self.wire(self.input(k, 0)?)?;
                let p = i32_data(&self.src.tensors[self.input(k, 1)?])?;
                let mut pads = p
                    .chunks_exact(2)
                    .map(|c| Ok((usize::try_from(c[0])?, usize::try_from(c[1])?)))
                    .collect::<TractResult<Vec<_>>>()?;
                if pads.len() == 4 {
                    // NHWC pairs in NCHW order.
                    pads = vec![pads[0], pads[3], pads[1], pads[2]];
                }
                let pad = Pad { pads, mode: PadMode::Constant(Arc::new(tensor0(0f32))) };
                self.model.wire_node(&name, pad, &[x])?[0]
            }
            Op::Relu => {
                let x = self.wire(self.input(k, 0)?)?;
                self.activation(&name, x, Activation::Relu)?
            }
            Op::Prelu => {
                // PRELU(x) = max(x, 0) + α · min(x, 0) (TFLite PRELU definition).
                let x = self.wire(self.input(k, 0)?)?;
                let ia = self.input(k, 1)?;
                if let Some(alpha) = self.prelu_slopes(ia, x)? {
                    self.model.wire_node(&name, Prelu { alpha }, &[x])?[0]
                } else {
                    // Slopes per element (or another broadcast): as the model gives them.
                    let alpha = self.operand(&name, ia, x)?;
                    let zero = self.scalar(&format!("{name}.zero"), 0.0)?;
                    let pos =
                        self.binary(&format!("{name}.pos"), Box::new(tract_core::ops::math::max()), x, zero)?;
                    let neg =
                        self.binary(&format!("{name}.neg"), Box::new(tract_core::ops::math::min()), x, zero)?;
                    let scaled = self.binary(
                        &format!("{name}.scaled"),
                        Box::new(tract_core::ops::math::mul()),
                        neg,
                        alpha,
                    )?;
                    self.binary(&name, Box::new(tract_core::ops::math::add()), pos, scaled)?
                }
            }
            Op::Logistic => {
                let x = self.wire(self.input(k, 0)?)?;
                self.model.wire_node(&name, tract_core::ops::nn::sigmoid(), &[x])?[0]
            }
            Op::Unsupported(what) => bail!("operator {k} ({what}) is not supported by the importer"),
        };
        self.wires.insert(out, y);
        Ok(())
    }
}

/// Builds and optimises `src` with its single input fixed to its declared shape.
pub fn build(src: &Model) -> TractResult<Net> {
    ensure!(src.inputs.len() == 1, "model has {} inputs, expected 1", src.inputs.len());
    let input = &src.tensors[src.inputs[0]];
    ensure!(input.dtype == DType::F32, "model input is {:?}, expected f32", input.dtype);
    let mut b = Builder { src, model: TypedModel::default(), wires: HashMap::new(), consts: HashMap::new() };
    let run_shape = match input.shape[..] {
        [n, h, w, c] => vec![n, c, h, w],
        _ => input.shape.clone(),
    };
    let x = b.model.add_source("input", f32::fact(&run_shape))?;
    b.wires.insert(src.inputs[0], x);
    for k in 0..src.operators.len() {
        b.operator(k)?;
    }
    let mut outs = Vec::new();
    for o in &src.outputs {
        let w = b
            .wires
            .get(o)
            .copied()
            .ok_or_else(|| format_err!("output '{}' is not computed", src.tensors[*o].name))?;
        outs.push(b.transposed_to_nhwc(&format!("output.{o}"), w)?);
    }
    b.model.select_output_outlets(&outs)?;
    let plan = b.model.into_optimized()?.into_runnable()?;
    Ok(Net { plan, input_shape: input.shape.clone(), run_shape })
}
