//! Writes small ONNX models for the tests: a minimal protobuf encoder for the few ModelProto fields a graph
//! of `Constant` nodes needs (onnx.proto field numbers in the comments). The graphs declare an image input of
//! the size a model card states and emit fixed output tensors, so a decoder sees exactly the layout it claims
//! to read, through the real ONNX Runtime.

#![allow(dead_code)]

pub enum Data {
    F32(Vec<f32>),
    I32(Vec<i32>),
}

pub struct Output {
    pub name: &'static str,
    pub dims: Vec<i64>,
    pub data: Data,
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn key(out: &mut Vec<u8>, field: u32, wire: u32) {
    varint(out, ((field << 3) | wire) as u64);
}

fn int(out: &mut Vec<u8>, field: u32, v: i64) {
    key(out, field, 0);
    varint(out, v as u64);
}

fn bytes(out: &mut Vec<u8>, field: u32, b: &[u8]) {
    key(out, field, 2);
    varint(out, b.len() as u64);
    out.extend_from_slice(b);
}

/// TensorProto: dims = 1, data_type = 2 (FLOAT 1, INT32 6), raw_data = 9.
fn tensor(dims: &[i64], data: &Data) -> Vec<u8> {
    let mut t = Vec::new();
    for d in dims {
        int(&mut t, 1, *d);
    }
    let (ty, raw): (i64, Vec<u8>) = match data {
        Data::F32(v) => (1, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        Data::I32(v) => (6, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
    };
    int(&mut t, 2, ty);
    bytes(&mut t, 9, &raw);
    t
}

/// ValueInfoProto: name = 1, type = 2 → TypeProto.tensor_type = 1 → {elem_type = 1, shape = 2 → dim = 1 →
/// dim_value = 1}.
fn value_info(name: &str, elem_type: i64, dims: &[i64]) -> Vec<u8> {
    let mut shape = Vec::new();
    for d in dims {
        let mut dim = Vec::new();
        int(&mut dim, 1, *d);
        bytes(&mut shape, 1, &dim);
    }
    let mut tensor_type = Vec::new();
    int(&mut tensor_type, 1, elem_type);
    bytes(&mut tensor_type, 2, &shape);
    let mut type_proto = Vec::new();
    bytes(&mut type_proto, 1, &tensor_type);
    let mut v = Vec::new();
    bytes(&mut v, 1, name.as_bytes());
    bytes(&mut v, 2, &type_proto);
    v
}

/// A model with float inputs `inputs` (name, dims) and one `Constant` node per output. Opset 17.
pub fn constant_model(inputs: &[(&str, Vec<i64>)], outputs: &[Output]) -> Vec<u8> {
    let mut graph = Vec::new();
    for o in outputs {
        // NodeProto: output = 2, op_type = 4, attribute = 5 → AttributeProto {name = 1, t = 5, type = 20 (TENSOR 4)}.
        let mut attr = Vec::new();
        bytes(&mut attr, 1, b"value");
        bytes(&mut attr, 5, &tensor(&o.dims, &o.data));
        int(&mut attr, 20, 4);
        let mut node = Vec::new();
        bytes(&mut node, 2, o.name.as_bytes());
        bytes(&mut node, 4, b"Constant");
        bytes(&mut node, 5, &attr);
        bytes(&mut graph, 1, &node); // GraphProto.node = 1
    }
    bytes(&mut graph, 2, b"test"); // GraphProto.name = 2
    for (name, dims) in inputs {
        bytes(&mut graph, 11, &value_info(name, 1, dims)); // GraphProto.input = 11
    }
    for o in outputs {
        let ty = if matches!(o.data, Data::F32(_)) { 1 } else { 6 };
        bytes(&mut graph, 12, &value_info(o.name, ty, &o.dims)); // GraphProto.output = 12
    }
    let mut model = Vec::new();
    int(&mut model, 1, 8); // ModelProto.ir_version = 1
    let mut opset = Vec::new();
    bytes(&mut opset, 1, b"");
    int(&mut opset, 2, 17);
    bytes(&mut model, 8, &opset); // ModelProto.opset_import = 8
    bytes(&mut model, 7, &graph); // ModelProto.graph = 7
    model
}
