pub mod onnx_graph;
