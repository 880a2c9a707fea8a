//! A deterministic local-search maximiser of an integer objective over a box
//! of continuous inputs and a set of row indices (a solver's warm-start active
//! set): the falsification search of `worst_case` looks for the input that
//! costs the QP routine the most iterations.
//!
//! The objective is piecewise constant (an iteration count), so there is no
//! gradient to follow: the search walks. From each seed it tries one move at
//! a time — a step along one coordinate, a step along a random direction, or
//! adding, dropping or swapping one row — keeps it if the count does not
//! drop (moves along a plateau are how it crosses the flat regions), and
//! halves the step after `PATIENCE` moves without a strict gain. When the
//! step is below `MIN_STEP` it restarts, from the seeds in turn and from the
//! best point found so far. Steps are fractions of each coordinate's width.
//! Everything comes from one seeded [`Rng`], so a given budget and seed give
//! the same result on every run.

use crate::sim::rng::Rng;

/// One point of the search space.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The continuous inputs, inside the box.
    pub x: Vec<f64>,
    /// Row indices (`< rows`, distinct, at most `max_rows` of them), in order.
    pub rows: Vec<usize>,
}

/// Where the search may go.
#[derive(Clone, Debug)]
pub struct Space {
    /// Box of the continuous inputs (`lo[i] <= hi[i]`).
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// Rows to choose from (0 = no discrete part).
    pub rows: usize,
    /// Most rows in a candidate.
    pub max_rows: usize,
}

/// The result of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// Largest objective value seen, and the first candidate that reached it.
    pub value: u32,
    pub at: Candidate,
    /// Largest value among the seeds alone (after they were moved into the space).
    pub seed_value: u32,
    /// Objective evaluations spent (the seeds' included).
    pub evaluations: usize,
}

/// Initial step, a fraction of each coordinate's width.
const INITIAL_STEP: f64 = 0.25;
/// Below this step a walk ends and the next restart begins.
const MIN_STEP: f64 = 1.0 / 256.0;
/// Moves without a strict gain before the step is halved.
const PATIENCE: usize = 12;

impl Space {
    /// `c` moved into the space: coordinates clamped into the box, rows out
    /// of range or repeated dropped, at most `max_rows` kept.
    pub fn admit(&self, c: &Candidate) -> Candidate {
        let x = c.x.iter().zip(self.lo.iter().zip(&self.hi)).map(|(&v, (&lo, &hi))| v.clamp(lo, hi)).collect();
        let mut rows: Vec<usize> = vec![];
        for &r in &c.rows {
            if r < self.rows && !rows.contains(&r) && rows.len() < self.max_rows {
                rows.push(r);
            }
        }
        Candidate { x, rows }
    }

    /// Coordinates that can move (a positive width).
    fn free(&self) -> Vec<usize> {
        (0..self.lo.len()).filter(|&i| self.hi[i] > self.lo[i]).collect()
    }

    /// A random element of `0..n` (n > 0).
    fn pick(rng: &mut Rng, n: usize) -> usize {
        ((rng.uniform() * n as f64) as usize).min(n - 1)
    }

    /// A random row not in `rows` (there is one: `rows.len() < self.rows`).
    fn new_row(&self, rows: &[usize], rng: &mut Rng) -> usize {
        let outside: Vec<usize> = (0..self.rows).filter(|r| !rows.contains(r)).collect();
        outside[Self::pick(rng, outside.len())]
    }

    /// One move from `c` with step `step` (a fraction of the widths).
    fn neighbour(&self, c: &Candidate, step: f64, free: &[usize], rng: &mut Rng) -> Candidate {
        let mut next = c.clone();
        let discrete = self.rows > 0 && self.max_rows > 0;
        let kind = match (free.is_empty(), discrete) {
            (true, _) => 2,
            (false, false) => Self::pick(rng, 2),
            (false, true) => Self::pick(rng, 3),
        };
        let width = |i: usize| self.hi[i] - self.lo[i];
        match kind {
            0 => {
                let i = free[Self::pick(rng, free.len())];
                let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                next.x[i] += sign * step * width(i);
            }
            1 => {
                let d: Vec<f64> = free.iter().map(|_| rng.normal()).collect();
                let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt().max(f64::MIN_POSITIVE);
                for (&i, v) in free.iter().zip(&d) {
                    next.x[i] += step * width(i) * v / norm;
                }
            }
            _ => {
                let n = next.rows.len();
                let can_add = n < self.max_rows && n < self.rows;
                let can_swap = n > 0 && n < self.rows;
                // add, drop or swap, among those possible
                let moves: Vec<u8> = [(0, can_add), (1, n > 0), (2, can_swap)]
                    .into_iter()
                    .filter_map(|(m, ok)| ok.then_some(m))
                    .collect();
                match moves.get(Self::pick(rng, moves.len().max(1))) {
                    Some(0) => next.rows.push(self.new_row(&next.rows, rng)),
                    Some(1) => {
                        next.rows.remove(Self::pick(rng, n));
                    }
                    Some(_) => {
                        let k = Self::pick(rng, n);
                        next.rows[k] = self.new_row(&next.rows, rng);
                    }
                    None => {}
                }
            }
        }
        self.admit(&next)
    }
}

/// Maximise `objective` over `space`, starting from `seeds`, with at most
/// `budget` evaluations and the random stream of `rng_seed`. `None` when
/// there is nothing to evaluate (no seed or no budget).
pub fn maximise(
    space: &Space,
    seeds: &[Candidate],
    budget: usize,
    rng_seed: u64,
    mut objective: impl FnMut(&Candidate) -> u32,
) -> Option<Found> {
    let mut rng = Rng::new(rng_seed);
    let free = space.free();
    let mut spent = 0;
    let mut starts: Vec<(u32, Candidate)> = vec![];
    for s in seeds.iter().take(budget) {
        let c = space.admit(s);
        spent += 1;
        starts.push((objective(&c), c));
    }
    // best seeds first; a stable sort keeps the given order among equals
    starts.sort_by_key(|s| std::cmp::Reverse(s.0));
    let (seed_value, first) = starts.first().cloned()?;
    let mut best = Found { value: seed_value, at: first, seed_value, evaluations: 0 };
    let mut restart = 0;
    while spent < budget {
        // seeds in turn, every other walk from the best so far
        let (mut value, mut current) =
            if restart % 2 == 1 { (best.value, best.at.clone()) } else { starts[(restart / 2) % starts.len()].clone() };
        restart += 1;
        let (mut step, mut stale) = (INITIAL_STEP, 0);
        while spent < budget && step >= MIN_STEP {
            let next = space.neighbour(&current, step, &free, &mut rng);
            let v = objective(&next);
            spent += 1;
            if v > best.value {
                (best.value, best.at) = (v, next.clone());
            }
            stale = if v > value { 0 } else { stale + 1 };
            if v >= value {
                (value, current) = (v, next);
            }
            if stale >= PATIENCE {
                (step, stale) = (step * 0.5, 0);
            }
        }
    }
    best.evaluations = spent;
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::worst_case::{self, qp};
    use crate::reference::mpc_qp::QpData;
    use nalgebra::{DMatrix, DVector};

    const NV: usize = 4;

    /// min ½|z|² − xᵀz subject to −1 ≤ z_i ≤ 1: rows 2i (z_i ≤ 1) and 2i+1 (−z_i ≤ 1).
    fn box_qp(x: &[f64]) -> QpData {
        let mut g = DMatrix::zeros(2 * NV, NV);
        for i in 0..NV {
            g[(2 * i, i)] = 1.0;
            g[(2 * i + 1, i)] = -1.0;
        }
        QpData {
            hessian: DMatrix::identity(NV, NV),
            gradient: DVector::from_iterator(NV, x.iter().map(|v| -v)),
            g,
            w: DVector::from_element(2 * NV, 1.0),
        }
    }

    /// Iterations of the emitted routine on [`box_qp`] from the warm start `rows`.
    fn routine(c: &Candidate) -> u32 {
        let mut warm = qp::QpActiveSet::new();
        for (k, &r) in c.rows.iter().enumerate() {
            warm.idx[k] = r;
        }
        warm.n = c.rows.len();
        let mut ws = qp::QpWorkspace::new();
        let (outcome, _) = worst_case::solve(&box_qp(&c.x), &mut warm, &mut ws, 1000);
        assert_eq!(outcome.status, qp::QpStatus::Optimal);
        outcome.iterations
    }

    /// The count worked out by hand: the rows decouple (H = I); per
    /// coordinate the optimum holds bound `opt` (upper if x_i > 1, lower if
    /// x_i < −1, none inside); a warm row that is not `opt` is removed (one
    /// iteration), an `opt` not warm is added (one). The two rows of a
    /// coordinate are dependent: the routine skips the second warm one.
    fn by_hand(c: &Candidate) -> u32 {
        (0..NV)
            .map(|i| {
                let opt = if c.x[i] > 1.0 {
                    Some(2 * i)
                } else if c.x[i] < -1.0 {
                    Some(2 * i + 1)
                } else {
                    None
                };
                let warm = c.rows.iter().copied().find(|r| r / 2 == i);
                u32::from(warm.is_some() && warm != opt) + u32::from(opt.is_some() && warm != opt)
            })
            .sum()
    }

    fn space() -> Space {
        Space { lo: vec![-3.0; NV], hi: vec![3.0; NV], rows: 2 * NV, max_rows: NV }
    }

    /// Seeds that cost nothing: the origin cold, and a warm start that is right.
    fn seeds() -> Vec<Candidate> {
        vec![Candidate { x: vec![0.0; NV], rows: vec![] }, Candidate { x: vec![2.0, 0.0, 0.0, 0.0], rows: vec![0] }]
    }

    #[test]
    fn the_hand_count_is_the_routines_count() {
        let mut rng = Rng::new(3);
        let s = space();
        for _ in 0..300 {
            let x: Vec<f64> = (0..NV).map(|_| 6.0 * rng.uniform() - 3.0).collect();
            let mut rows = vec![];
            for i in 0..NV {
                // none, either bound, or both (in either order)
                match Space::pick(&mut rng, 5) {
                    0 => {}
                    1 => rows.push(2 * i),
                    2 => rows.push(2 * i + 1),
                    3 => rows.extend([2 * i, 2 * i + 1]),
                    _ => rows.extend([2 * i + 1, 2 * i]),
                }
            }
            let c = s.admit(&Candidate { x, rows });
            assert_eq!(routine(&c), by_hand(&c), "{c:?}");
        }
    }

    #[test]
    fn the_search_finds_the_known_worst_of_2nv_and_a_small_budget_does_not() {
        // 2·nv: every coordinate beyond one bound, warm-started on the other
        let known = 2 * NV as u32;
        assert!(seeds().iter().all(|c| by_hand(c) < 2), "the seeds are far from the worst");
        // any random stream gets there (400 evaluations sufficed for each of these)
        for rng_seed in [11, 1, 2, 3, 4] {
            let found = maximise(&space(), &seeds(), 3000, rng_seed, routine).expect("a budget and seeds");
            assert_eq!(found.value, known, "{found:?}");
            assert_eq!(by_hand(&found.at), known, "the reported input is a worst one: {:?}", found.at);
            assert_eq!(routine(&found.at), found.value, "re-solving the reported input gives its count");
            assert!(found.evaluations == 3000 && found.value > found.seed_value);
        }
        // four warm rows are needed and each move adds at most one: the two
        // seeds and three moves cannot get there, nor can the seeds alone
        let short = maximise(&space(), &seeds(), 5, 11, routine).unwrap();
        assert!(short.value < known && short.evaluations == 5, "{short:?}");
        let none = maximise(&space(), &seeds(), seeds().len(), 11, routine).unwrap();
        assert_eq!(none.value, none.seed_value);
        assert!(maximise(&space(), &seeds(), 0, 11, routine).is_none(), "budget 0 disables the search");
    }

    #[test]
    fn the_search_finds_a_unique_peak_off_the_seeds_and_is_reproducible() {
        // a staircase rising to one cell around p (width 1/64 of the box)
        let p = [0.71, -0.33, 0.05];
        let level = |c: &Candidate| {
            let d = c.x.iter().zip(&p).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            (20.0 - (d * 64.0).ceil()).max(0.0) as u32
        };
        let space = Space { lo: vec![-1.0; 3], hi: vec![1.0; 3], rows: 0, max_rows: 0 };
        let seeds = [Candidate { x: vec![-0.9, 0.9, -0.9], rows: vec![] }];
        assert_eq!(level(&seeds[0]), 0);
        let a = maximise(&space, &seeds, 4000, 5, level).unwrap();
        assert_eq!(a.value, 19, "{a:?}");
        assert!(a.at.x.iter().zip(&p).all(|(x, q)| (x - q).abs() <= 1.0 / 64.0), "{a:?}");
        assert_eq!(maximise(&space, &seeds, 4000, 5, level).unwrap(), a, "same seed, same result");
        let short = maximise(&space, &seeds, 20, 5, level).unwrap();
        assert!(short.value < 19, "{short:?}");
    }
}
