//! nalgebra against faer on the dense operations of the offline design, at
//! plant sizes n = 20, 50, 100, 200 states (issue 15: "faer, where it earns
//! its place"): a matrix product, an LU solve with n right-hand sides (the
//! Riccati doubling, the rest states, the matrix exponential's Padé solve),
//! and condensing over a horizon p (the products C A^k B, k = 1..p, of the
//! prediction). Both single-threaded (faer with `Par::Seq`): the design runs
//! one grid point per core.
//!
//!     cargo bench --manifest-path bench/criterion/Cargo.toml --bench linalg
//!     python3 bench/linalg_table.py     # the table of docs/linalg.md from criterion's estimates

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 4] = [20, 50, 100, 200];
const HORIZONS: [usize; 2] = [50, 200];

/// A well-conditioned, non-symmetric test matrix (diagonally dominant).
fn entry(n: usize, i: usize, j: usize) -> f64 {
    let x = ((i * 31 + j * 17) % 97) as f64 / 97.0 - 0.5;
    if i == j { n as f64 + x } else { x }
}

/// A stable discrete-time A (spectral radius < 1) for the condensing powers.
fn stable(n: usize, i: usize, j: usize) -> f64 {
    entry(n, i, j) / (2.0 * n as f64)
}

/// Both libraries compute the same thing (else the timing compares nothing).
fn same(a: &nalgebra::DMatrix<f64>, b: impl Fn(usize, usize) -> f64, what: &str) {
    let scale = a.amax().max(1.0);
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            assert!((a[(i, j)] - b(i, j)).abs() <= 1e-12 * scale, "{what}: nalgebra and faer differ at ({i}, {j})");
        }
    }
}

fn products(c: &mut Criterion) {
    let mut g = c.benchmark_group("matmul");
    for n in SIZES {
        let (a, b) = (
            nalgebra::DMatrix::from_fn(n, n, |i, j| entry(n, i, j)),
            nalgebra::DMatrix::from_fn(n, n, |i, j| entry(n, j, i)),
        );
        g.bench_with_input(BenchmarkId::new("nalgebra", n), &n, |bench, _| bench.iter(|| black_box(&a * &b)));
        let (fa, fb) =
            (faer::Mat::from_fn(n, n, |i, j| entry(n, i, j)), faer::Mat::from_fn(n, n, |i, j| entry(n, j, i)));
        same(&(&a * &b), |i, j| (&fa * &fb)[(i, j)], "matmul");
        g.bench_with_input(BenchmarkId::new("faer", n), &n, |bench, _| bench.iter(|| black_box(&fa * &fb)));
    }
    g.finish();
}

fn lu_solves(c: &mut Criterion) {
    use faer::linalg::solvers::Solve;
    let mut g = c.benchmark_group("lu_solve");
    for n in SIZES {
        let a = nalgebra::DMatrix::from_fn(n, n, |i, j| entry(n, i, j));
        let b = nalgebra::DMatrix::from_fn(n, n, |i, j| entry(n, j, i));
        g.bench_with_input(BenchmarkId::new("nalgebra", n), &n, |bench, _| {
            bench.iter(|| black_box(a.clone().lu().solve(&b)))
        });
        let fa = faer::Mat::from_fn(n, n, |i, j| entry(n, i, j));
        let fb = faer::Mat::from_fn(n, n, |i, j| entry(n, j, i));
        let x = fa.partial_piv_lu().solve(&fb);
        same(&a.clone().lu().solve(&b).unwrap(), |i, j| x[(i, j)], "lu_solve");
        g.bench_with_input(BenchmarkId::new("faer", n), &n, |bench, _| {
            bench.iter(|| black_box(fa.partial_piv_lu().solve(&fb)))
        });
    }
    g.finish();
}

fn condensing(c: &mut Criterion) {
    let mut g = c.benchmark_group("condense");
    for n in [20, 50, 100] {
        for p in HORIZONS {
            let id = format!("n{n}_p{p}");
            let a = nalgebra::DMatrix::from_fn(n, n, |i, j| stable(n, i, j));
            let (b, cm) = (
                nalgebra::DMatrix::from_fn(n, 1, |i, _| 1.0 / (1.0 + i as f64)),
                nalgebra::DMatrix::from_fn(1, n, |_, j| 1.0 / (1.0 + j as f64)),
            );
            g.bench_function(BenchmarkId::new("nalgebra", &id), |bench| {
                bench.iter(|| {
                    // Ψ rows C A^k (1 x n each) and the Markov parameters C A^k B
                    let mut power = a.clone();
                    let mut markov = 0.0;
                    for _ in 0..p {
                        let row = &cm * &power;
                        markov += (&row * &b)[(0, 0)];
                        power = &a * &power;
                    }
                    black_box(markov)
                })
            });
            let fa = faer::Mat::from_fn(n, n, |i, j| stable(n, i, j));
            let fb = faer::Mat::from_fn(n, 1, |i, _| 1.0 / (1.0 + i as f64));
            let fc = faer::Mat::from_fn(1, n, |_, j| 1.0 / (1.0 + j as f64));
            g.bench_function(BenchmarkId::new("faer", &id), |bench| {
                bench.iter(|| {
                    let mut power = fa.clone();
                    let mut markov = 0.0;
                    for _ in 0..p {
                        let row = &fc * &power;
                        markov += (&row * &fb)[(0, 0)];
                        power = &fa * &power;
                    }
                    black_box(markov)
                })
            });
        }
    }
    g.finish();
}

fn config() -> Criterion {
    faer::set_global_parallelism(faer::Par::Seq);
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
}

criterion_group! { name = linalg; config = config(); targets = products, lu_solves, condensing }
criterion_main!(linalg);
