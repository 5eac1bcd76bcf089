//! A small reader of the TFLite flatbuffer (`schema.fbs` of TensorFlow Lite, schema
//! version 3): just the tables the two MediaPipe face models use (Model, OperatorCode,
//! SubGraph, Tensor, Buffer, Operator and the option tables of the nine builtin ops they
//! contain). Safe code only: every offset is bounds-checked, a damaged file is an error.
//!
//! Flatbuffer layout (flatbuffers.dev "Internals"): a `u32` offset to the root table at 0;
//! a table starts with an `i32` back-offset to its vtable; the vtable lists `u16` field
//! offsets (0 = absent, default value); offset fields (tables, vectors, strings) hold a
//! `u32` relative to their own position; a vector is a `u32` length then its elements.

/// What went wrong reading the flatbuffer (the caller adds the file name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatError(pub String);

type R<T> = std::result::Result<T, FormatError>;

fn err<T>(m: impl Into<String>) -> R<T> {
    Err(FormatError(m.into()))
}

/// A byte buffer with checked little-endian reads.
#[derive(Clone, Copy)]
struct Buf<'a>(&'a [u8]);

impl<'a> Buf<'a> {
    fn bytes(&self, at: usize, n: usize) -> R<&'a [u8]> {
        at.checked_add(n).and_then(|end| self.0.get(at..end)).ok_or_else(|| {
            FormatError(format!("offset {at}+{n} past the end of the file ({} bytes)", self.0.len()))
        })
    }
    fn u8(&self, at: usize) -> R<u8> {
        Ok(self.bytes(at, 1)?[0])
    }
    fn u16(&self, at: usize) -> R<u16> {
        let b = self.bytes(at, 2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&self, at: usize) -> R<u32> {
        let b = self.bytes(at, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn i32(&self, at: usize) -> R<i32> {
        Ok(self.u32(at)? as i32)
    }
    /// Follows a `u32` forward offset stored at `at`.
    fn deref(&self, at: usize) -> R<usize> {
        let off = self.u32(at)? as usize;
        at.checked_add(off).ok_or_else(|| FormatError("offset overflow".into()))
    }
}

/// One table: its position and its vtable.
#[derive(Clone, Copy)]
struct Table<'a> {
    buf: Buf<'a>,
    pos: usize,
    vtable: usize,
    vt_len: usize,
}

impl<'a> Table<'a> {
    fn at(buf: Buf<'a>, pos: usize) -> R<Self> {
        let back = buf.i32(pos)? as i64;
        let vtable = pos as i64 - back;
        if vtable < 0 || vtable as usize >= buf.0.len() {
            return err(format!("table at {pos} has its vtable outside the file"));
        }
        let vtable = vtable as usize;
        let vt_len = buf.u16(vtable)? as usize;
        Ok(Table { buf, pos, vtable, vt_len })
    }
    /// Absolute position of field `id`, or `None` when absent.
    fn field(&self, id: usize) -> R<Option<usize>> {
        let slot = 4 + 2 * id;
        if slot + 2 > self.vt_len {
            return Ok(None);
        }
        let off = self.buf.u16(self.vtable + slot)? as usize;
        Ok((off != 0).then_some(self.pos + off))
    }
    fn u8_or(&self, id: usize, default: u8) -> R<u8> {
        self.field(id)?.map_or(Ok(default), |p| self.buf.u8(p))
    }
    fn i32_or(&self, id: usize, default: i32) -> R<i32> {
        self.field(id)?.map_or(Ok(default), |p| self.buf.i32(p))
    }
    fn table(&self, id: usize) -> R<Option<Table<'a>>> {
        match self.field(id)? {
            Some(p) => Ok(Some(Table::at(self.buf, self.buf.deref(p)?)?)),
            None => Ok(None),
        }
    }
    /// (start of elements, length) of a vector field.
    fn vector(&self, id: usize) -> R<Option<(usize, usize)>> {
        match self.field(id)? {
            Some(p) => {
                let v = self.buf.deref(p)?;
                let n = self.buf.u32(v)? as usize;
                Ok(Some((v + 4, n)))
            }
            None => Ok(None),
        }
    }
    fn i32_vector(&self, id: usize) -> R<Vec<i32>> {
        let Some((start, n)) = self.vector(id)? else { return Ok(Vec::new()) };
        self.buf.bytes(start, n.checked_mul(4).ok_or_else(|| FormatError("vector too long".into()))?)?;
        (0..n).map(|i| self.buf.i32(start + 4 * i)).collect()
    }
    fn bytes_vector(&self, id: usize) -> R<&'a [u8]> {
        let Some((start, n)) = self.vector(id)? else { return Ok(&[]) };
        self.buf.bytes(start, n)
    }
    fn string(&self, id: usize) -> R<String> {
        Ok(String::from_utf8_lossy(self.bytes_vector(id)?).into_owned())
    }
    fn tables(&self, id: usize) -> R<Vec<Table<'a>>> {
        let Some((start, n)) = self.vector(id)? else { return Ok(Vec::new()) };
        (0..n).map(|i| Table::at(self.buf, self.buf.deref(start + 4 * i)?)).collect()
    }
}

/// Element types of tensors (schema `TensorType`), the ones these models use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DType {
    F32,
    F16,
    I32,
    Other(u8),
}

/// One tensor of the subgraph.
#[derive(Clone, Debug)]
pub struct Tensor {
    pub name: String,
    pub shape: Vec<usize>,
    pub dtype: DType,
    /// Constant contents (little-endian bytes), empty for activations.
    pub data: Vec<u8>,
}

/// Padding of convolutions and pools (schema `Padding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Padding {
    Same,
    Valid,
}

/// Fused activation (schema `ActivationFunctionType`), the ones the importer handles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    None,
    Relu,
    Relu6,
    Other(u8),
}

/// The operators of the two models, with their options.
#[derive(Clone, Debug, PartialEq)]
pub enum Op {
    Conv2d {
        padding: Padding,
        stride: [usize; 2],
        dilation: [usize; 2],
        act: Activation,
    },
    DepthwiseConv2d {
        padding: Padding,
        stride: [usize; 2],
        dilation: [usize; 2],
        multiplier: usize,
        act: Activation,
    },
    MaxPool2d {
        padding: Padding,
        stride: [usize; 2],
        filter: [usize; 2],
        act: Activation,
    },
    Add {
        act: Activation,
    },
    Concatenation {
        axis: i32,
        act: Activation,
    },
    Reshape,
    Pad,
    Relu,
    Prelu,
    Dequantize,
    Logistic,
    /// Any other builtin (by code) or a custom op (by name): refused by the importer.
    Unsupported(String),
}

/// One operator: what it is, which tensors it reads and writes.
#[derive(Clone, Debug)]
pub struct Operator {
    pub op: Op,
    pub inputs: Vec<Option<usize>>,
    pub outputs: Vec<usize>,
}

/// The first subgraph of a TFLite model.
#[derive(Clone, Debug)]
pub struct Model {
    pub tensors: Vec<Tensor>,
    pub inputs: Vec<usize>,
    pub outputs: Vec<usize>,
    pub operators: Vec<Operator>,
}

fn activation(v: u8) -> Activation {
    match v {
        0 => Activation::None,
        1 => Activation::Relu,
        3 => Activation::Relu6,
        o => Activation::Other(o),
    }
}

fn padding(v: u8) -> Padding {
    if v == 1 {
        Padding::Valid
    } else {
        Padding::Same
    }
}

fn positive(v: i32, what: &str) -> R<usize> {
    if v >= 1 {
        Ok(v as usize)
    } else {
        err(format!("{what} is {v}, must be ≥ 1"))
    }
}

/// Builtin operator codes (schema `BuiltinOperator`).
mod code {
    pub const ADD: i32 = 0;
    pub const CONCATENATION: i32 = 2;
    pub const CONV_2D: i32 = 3;
    pub const DEPTHWISE_CONV_2D: i32 = 4;
    pub const DEQUANTIZE: i32 = 6;
    pub const LOGISTIC: i32 = 14;
    pub const MAX_POOL_2D: i32 = 17;
    pub const RELU: i32 = 19;
    pub const RESHAPE: i32 = 22;
    pub const CUSTOM: i32 = 32;
    pub const PAD: i32 = 34;
    pub const PRELU: i32 = 54;
}

fn read_op(code: i32, custom: &str, options: Option<Table>) -> R<Op> {
    // Option tables: field ids in schema.fbs order (Conv2DOptions, DepthwiseConv2DOptions,
    // Pool2DOptions, AddOptions, ConcatenationOptions).
    let opt = |id: usize, default: i32| -> R<i32> { options.map_or(Ok(default), |t| t.i32_or(id, default)) };
    let opt8 = |id: usize| -> R<u8> { options.map_or(Ok(0), |t| t.u8_or(id, 0)) };
    Ok(match code {
        code::CONV_2D => Op::Conv2d {
            padding: padding(opt8(0)?),
            stride: [positive(opt(2, 1)?, "stride_h")?, positive(opt(1, 1)?, "stride_w")?],
            act: activation(opt8(3)?),
            dilation: [positive(opt(5, 1)?, "dilation_h")?, positive(opt(4, 1)?, "dilation_w")?],
        },
        code::DEPTHWISE_CONV_2D => Op::DepthwiseConv2d {
            padding: padding(opt8(0)?),
            stride: [positive(opt(2, 1)?, "stride_h")?, positive(opt(1, 1)?, "stride_w")?],
            multiplier: positive(opt(3, 1)?.max(1), "depth_multiplier")?,
            act: activation(opt8(4)?),
            dilation: [positive(opt(6, 1)?, "dilation_h")?, positive(opt(5, 1)?, "dilation_w")?],
        },
        code::MAX_POOL_2D => Op::MaxPool2d {
            padding: padding(opt8(0)?),
            stride: [positive(opt(2, 1)?, "stride_h")?, positive(opt(1, 1)?, "stride_w")?],
            filter: [positive(opt(4, 1)?, "filter_height")?, positive(opt(3, 1)?, "filter_width")?],
            act: activation(opt8(5)?),
        },
        code::ADD => Op::Add { act: activation(opt8(0)?) },
        code::CONCATENATION => Op::Concatenation { axis: opt(0, 0)?, act: activation(opt8(1)?) },
        code::RESHAPE => Op::Reshape,
        code::PAD => Op::Pad,
        code::RELU => Op::Relu,
        code::PRELU => Op::Prelu,
        code::DEQUANTIZE => Op::Dequantize,
        code::LOGISTIC => Op::Logistic,
        code::CUSTOM => Op::Unsupported(format!("custom op '{custom}'")),
        c => Op::Unsupported(format!("builtin op {c}")),
    })
}

fn dtype(v: u8) -> DType {
    match v {
        0 => DType::F32,
        1 => DType::F16,
        2 => DType::I32,
        o => DType::Other(o),
    }
}

/// Parses a TFLite model (first subgraph).
pub fn parse(bytes: &[u8]) -> R<Model> {
    let buf = Buf(bytes);
    if bytes.len() < 8 || &bytes[4..8] != b"TFL3" {
        return err("not a TFLite model (no TFL3 identifier)");
    }
    let model = Table::at(buf, buf.deref(0)?)?;
    // Model: version 0, operator_codes 1, subgraphs 2, description 3, buffers 4.
    let codes = model
        .tables(1)?
        .iter()
        .map(|c| {
            // OperatorCode: deprecated_builtin_code 0 (byte), custom_code 1, version 2,
            // builtin_code 3; the real code is the larger of the two (schema comment).
            let dep = c.u8_or(0, 0)? as i8 as i32;
            let full = c.i32_or(3, 0)?;
            Ok((dep.max(full), c.string(1)?))
        })
        .collect::<R<Vec<_>>>()?;
    let buffers = model.tables(4)?;
    let subgraphs = model.tables(2)?;
    let Some(sg) = subgraphs.first() else { return err("model has no subgraph") };
    // SubGraph: tensors 0, inputs 1, outputs 2, operators 3.
    let tensors = sg
        .tables(0)?
        .iter()
        .map(|t| {
            // Tensor: shape 0, type 1, buffer 2, name 3.
            let shape = t
                .i32_vector(0)?
                .into_iter()
                .map(|d| usize::try_from(d).map_err(|_| FormatError(format!("negative dimension {d}"))))
                .collect::<R<Vec<_>>>()?;
            let b = t.field(2)?.map_or(Ok(0), |p| buf.u32(p))? as usize;
            let data = match buffers.get(b) {
                // Buffer: data 0.
                Some(buffer) => buffer.bytes_vector(0)?.to_vec(),
                None if b == 0 => Vec::new(),
                None => return err(format!("tensor refers to buffer {b} of {}", buffers.len())),
            };
            Ok(Tensor { name: t.string(3)?, shape, dtype: dtype(t.u8_or(1, 0)?), data })
        })
        .collect::<R<Vec<_>>>()?;
    let index = |v: i32, what: &str| -> R<usize> {
        usize::try_from(v)
            .ok()
            .filter(|&i| i < tensors.len())
            .ok_or_else(|| FormatError(format!("{what} refers to tensor {v} of {}", tensors.len())))
    };
    let inputs = sg.i32_vector(1)?.into_iter().map(|i| index(i, "subgraph input")).collect::<R<_>>()?;
    let outputs = sg.i32_vector(2)?.into_iter().map(|i| index(i, "subgraph output")).collect::<R<_>>()?;
    let operators = sg
        .tables(3)?
        .iter()
        .map(|o| {
            // Operator: opcode_index 0, inputs 1, outputs 2, builtin_options_type 3,
            // builtin_options 4.
            let ci = o.field(0)?.map_or(Ok(0), |p| buf.u32(p))? as usize;
            let Some((code, custom)) = codes.get(ci) else {
                return err(format!("operator uses opcode {ci} of {}", codes.len()));
            };
            let op = read_op(*code, custom, o.table(4)?)?;
            let ins = o
                .i32_vector(1)?
                .into_iter()
                .map(|i| if i < 0 { Ok(None) } else { index(i, "operator input").map(Some) })
                .collect::<R<_>>()?;
            let outs = o.i32_vector(2)?.into_iter().map(|i| index(i, "operator output")).collect::<R<_>>()?;
            Ok(Operator { op, inputs: ins, outputs: outs })
        })
        .collect::<R<Vec<_>>>()?;
    Ok(Model { tensors, inputs, outputs, operators })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_non_tflite_and_truncated_files() {
        assert!(parse(b"").is_err());
        assert!(parse(b"abcdTFL2xxxx").is_err());
        // A root offset past the end.
        let mut b = vec![0xff, 0, 0, 0];
        b.extend_from_slice(b"TFL3");
        assert!(parse(&b).unwrap_err().0.contains("past the end"));
    }

    /// A hand-built flatbuffer: root table with one field (a vector of 2 i32).
    #[test]
    fn reads_a_vector_field_through_the_vtable() {
        // Layout: [0] root offset → 16; [4] "TFL3"; [8] vtable (len 6, table len 8,
        // field0 at +4); [14] pad; [16] table: soffset 8 (→ vtable at 8), field0 u32 → 24;
        // [24] vector len 2, 7, -3.
        let mut b = Vec::new();
        b.extend_from_slice(&16u32.to_le_bytes());
        b.extend_from_slice(b"TFL3");
        b.extend_from_slice(&6u16.to_le_bytes());
        b.extend_from_slice(&8u16.to_le_bytes());
        b.extend_from_slice(&4u16.to_le_bytes());
        b.extend_from_slice(&[0, 0]);
        b.extend_from_slice(&8i32.to_le_bytes());
        b.extend_from_slice(&4u32.to_le_bytes()); // at 20 → 24
        b.extend_from_slice(&2u32.to_le_bytes());
        b.extend_from_slice(&7i32.to_le_bytes());
        b.extend_from_slice(&(-3i32).to_le_bytes());
        let buf = Buf(&b);
        let t = Table::at(buf, buf.deref(0).unwrap()).unwrap();
        assert_eq!(t.i32_vector(0).unwrap(), vec![7, -3]);
        assert_eq!(t.field(1).unwrap(), None);
        assert_eq!(t.i32_or(1, 42).unwrap(), 42);
    }
}
