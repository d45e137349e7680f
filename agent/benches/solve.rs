//! The estimator's ridge least-squares solve on nalgebra against faer, on the window Algorithm 2 fits every
//! step: T = 30 samples of the cubic basis (20 terms) or of the sin/cos basis (35 terms).
//!
//! `cargo bench -p convcao-agent --bench solve`

use convcao_agent::cao::estimator::{ridge_solve, ridge_solve_faer};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;

fn window(n: usize, p: usize) -> (DMatrix<f64>, DVector<f64>) {
    let phi = DMatrix::from_fn(n, p, |i, j| if j == 0 { 1.0 } else { ((i * 7 + j * 13) as f64 * 0.37).sin() });
    let y = DVector::from_fn(n, |i, _| (i as f64 * 0.21).cos());
    (phi, y)
}

fn bench(c: &mut Criterion) {
    for p in [20, 35] {
        let (phi, y) = window(30, p);
        let (a, b) = (ridge_solve(&phi, &y, 30.0 * 1e-6).unwrap(), ridge_solve_faer(&phi, &y, 30.0 * 1e-6).unwrap());
        let worst = a.iter().zip(b.iter()).map(|(x, y)| (x - y).abs() / x.abs().max(1e-9)).fold(0.0, f64::max);
        assert!(worst < 1e-6, "the two solves disagree by {worst}");
        c.bench_function(&format!("ridge_nalgebra_30x{p}"), |bench| {
            bench.iter(|| ridge_solve(black_box(&phi), black_box(&y), 3e-5))
        });
        c.bench_function(&format!("ridge_faer_30x{p}"), |bench| {
            bench.iter(|| ridge_solve_faer(black_box(&phi), black_box(&y), 3e-5))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
