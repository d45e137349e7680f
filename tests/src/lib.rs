//! End-to-end tests of the swarm live in `tests/tests/`: they start the real `sim-server`, `coordinator` and
//! `agent` processes over Zenoh on loopback. This library will hold their shared harness (ports, process
//! handles, log readers) once those processes exist.
