//! The embedded city simulator. Its issue fills this crate: world generation, traffic, UAV dynamics, the CPU
//! rasteriser, ground truth and the Zenoh server.
