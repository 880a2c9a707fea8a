//! Linear interpolation of model tables in the scheduling variable rho.
//!
//! Every table of the LPV controller (discrete models, Kalman gains, condensed
//! prediction matrices) is stored at the grid points `rho_0 < … < rho_{N−1}`
//! and blended online between the two neighbouring points:
//!
//! ```text
//! T(rho) = (1 − w)·T[i] + w·T[i+1],   w = (rho − rho_i) / (rho_{i+1} − rho_i) ∈ [0, 1].
//! ```
//!
//! This convex form reproduces the stored tables exactly at the grid points
//! (`w = 0` or `w = 1`) and never extrapolates: outside the grid the end table is
//! held, because a linear model extrapolated beyond the trimmed envelope is not
//! trustworthy. A NaN rho (a failed speed sensor) selects the first grid point, so
//! the interpolation still returns finite tables; detecting the fault is the
//! caller's business.

use nalgebra::{DMatrix, DVector};

/// Why a scheduling grid was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// Fewer than two points: nothing to interpolate between.
    #[error("scheduling grid needs at least 2 points, got {count}")]
    TooFewPoints {
        /// Number of points given.
        count: usize,
    },
    /// A point is NaN or infinite.
    #[error("scheduling grid point rho[{index}] = {value} is not finite")]
    NonFinite {
        /// Index of the point.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A point is not greater than its predecessor.
    #[error("scheduling grid must be strictly increasing, but rho[{index}] = {value} <= rho[{}] = {previous}", index - 1)]
    NotStrictlyIncreasing {
        /// Index of the offending point.
        index: usize,
        /// The point before it.
        previous: f64,
        /// The offending point.
        value: f64,
    },
    /// The gap to the previous point overflows `f64` (weights would become NaN).
    #[error("scheduling grid gap rho[{index}] − rho[{}] = {value} − {previous} overflows f64", index - 1)]
    SpacingNotFinite {
        /// Index of the point after the gap.
        index: usize,
        /// The point before the gap.
        previous: f64,
        /// The point after the gap.
        value: f64,
    },
}

/// A validated scheduling grid: at least two finite, strictly increasing points.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    rho: Vec<f64>,
}

/// Where a rho falls: `value = (1 − weight)·T[index] + weight·T[index + 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Index of the left grid point of the segment (`0 ..= N − 2`).
    pub index: usize,
    /// Interpolation weight of the right grid point, in `[0, 1]`.
    pub weight: f64,
}

impl Grid {
    /// Validates and wraps the grid points.
    pub fn new(rho: Vec<f64>) -> Result<Grid, GridError> {
        if rho.len() < 2 {
            return Err(GridError::TooFewPoints { count: rho.len() });
        }
        if let Some(index) = rho.iter().position(|x| !x.is_finite()) {
            return Err(GridError::NonFinite { index, value: rho[index] });
        }
        for index in 1..rho.len() {
            let (previous, value) = (rho[index - 1], rho[index]);
            if value <= previous {
                return Err(GridError::NotStrictlyIncreasing { index, previous, value });
            }
            if !(value - previous).is_finite() {
                return Err(GridError::SpacingNotFinite { index, previous, value });
            }
        }
        Ok(Grid { rho })
    }

    /// The grid points, strictly increasing.
    pub fn points(&self) -> &[f64] {
        &self.rho
    }

    /// Returns the segment and weight for `rho`, clamped to the grid; NaN maps to the first point.
    pub fn locate(&self, rho: f64) -> Segment {
        let last = self.rho.len() - 1;
        if rho.is_nan() || rho <= self.rho[0] {
            return Segment { index: 0, weight: 0.0 };
        }
        if rho >= self.rho[last] {
            return Segment { index: last - 1, weight: 1.0 };
        }
        // rho_0 < rho < rho_last: the first point above rho has index 1 ..= last.
        let index = self.rho.partition_point(|&point| point <= rho) - 1;
        let (left, right) = (self.rho[index], self.rho[index + 1]);
        let weight = ((rho - left) / (right - left)).clamp(0.0, 1.0);
        Segment { index, weight }
    }

    /// Interpolates a table of matrices (one per grid point) at `rho`.
    ///
    /// # Panics
    /// If `tables` does not hold one matrix per grid point or the matrices differ in shape.
    pub fn interp_matrix(&self, tables: &[DMatrix<f64>], rho: f64) -> DMatrix<f64> {
        self.check_tables(tables.len());
        let shape = tables[0].shape();
        assert!(tables.iter().all(|t| t.shape() == shape), "interp_matrix: all tables must have the same shape");
        let Segment { index, weight } = self.locate(rho);
        &tables[index] * (1.0 - weight) + &tables[index + 1] * weight
    }

    /// Interpolates a table of vectors (one per grid point) at `rho`.
    ///
    /// # Panics
    /// If `tables` does not hold one vector per grid point or the vectors differ in length.
    pub fn interp_vector(&self, tables: &[DVector<f64>], rho: f64) -> DVector<f64> {
        self.check_tables(tables.len());
        let len = tables[0].len();
        assert!(tables.iter().all(|t| t.len() == len), "interp_vector: all tables must have the same length");
        let Segment { index, weight } = self.locate(rho);
        &tables[index] * (1.0 - weight) + &tables[index + 1] * weight
    }

    /// Interpolates one value per grid point at `rho`.
    ///
    /// # Panics
    /// If `values` does not hold one value per grid point.
    pub fn interp_scalar(&self, values: &[f64], rho: f64) -> f64 {
        self.check_tables(values.len());
        let Segment { index, weight } = self.locate(rho);
        values[index] * (1.0 - weight) + values[index + 1] * weight
    }

    /// Panics unless there is one table per grid point.
    fn check_tables(&self, count: usize) {
        assert_eq!(count, self.rho.len(), "interpolation needs one table per grid point");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A strictly increasing grid of 2–12 points built from positive gaps.
    fn grid_points() -> impl Strategy<Value = Vec<f64>> {
        (-100.0f64..100.0, proptest::collection::vec(1e-3f64..50.0, 1..12)).prop_map(|(start, gaps)| {
            let mut points = vec![start];
            for gap in gaps {
                let next = points[points.len() - 1] + gap;
                points.push(next);
            }
            points
        })
    }

    fn matrices(count: usize, rows: usize, cols: usize) -> impl Strategy<Value = Vec<DMatrix<f64>>> {
        proptest::collection::vec(
            proptest::collection::vec(-10.0f64..10.0, rows * cols)
                .prop_map(move |data| DMatrix::from_vec(rows, cols, data)),
            count,
        )
    }

    #[test]
    fn rejects_bad_grids() {
        assert_eq!(Grid::new(vec![]), Err(GridError::TooFewPoints { count: 0 }));
        assert_eq!(Grid::new(vec![1.0]), Err(GridError::TooFewPoints { count: 1 }));
        assert!(matches!(
            Grid::new(vec![0.0, 1.0, f64::NAN]),
            Err(GridError::NonFinite { index: 2, value }) if value.is_nan()
        ));
        assert_eq!(
            Grid::new(vec![f64::NEG_INFINITY, 1.0]),
            Err(GridError::NonFinite { index: 0, value: f64::NEG_INFINITY })
        );
        assert_eq!(
            Grid::new(vec![0.0, 1.0, 1.0, 2.0]),
            Err(GridError::NotStrictlyIncreasing { index: 2, previous: 1.0, value: 1.0 })
        );
        assert_eq!(
            Grid::new(vec![0.0, 2.0, 1.5]),
            Err(GridError::NotStrictlyIncreasing { index: 2, previous: 2.0, value: 1.5 })
        );
        assert_eq!(
            Grid::new(vec![-1e308, 1e308]),
            Err(GridError::SpacingNotFinite { index: 1, previous: -1e308, value: 1e308 })
        );
        let message = GridError::NotStrictlyIncreasing { index: 2, previous: 2.0, value: 1.5 }.to_string();
        assert!(message.contains("rho[2] = 1.5") && message.contains("rho[1] = 2"), "{message}");
    }

    #[test]
    fn locate_follows_the_documented_convention() {
        let grid = Grid::new(vec![0.0, 1.0, 3.0]).expect("valid grid");
        let at = |rho| grid.locate(rho);
        assert_eq!(at(-5.0), Segment { index: 0, weight: 0.0 });
        assert_eq!(at(f64::NEG_INFINITY), Segment { index: 0, weight: 0.0 });
        assert_eq!(at(f64::NAN), Segment { index: 0, weight: 0.0 });
        assert_eq!(at(0.0), Segment { index: 0, weight: 0.0 });
        assert_eq!(at(0.25), Segment { index: 0, weight: 0.25 });
        assert_eq!(at(1.0), Segment { index: 1, weight: 0.0 });
        assert_eq!(at(2.5), Segment { index: 1, weight: 0.75 });
        assert_eq!(at(3.0), Segment { index: 1, weight: 1.0 });
        assert_eq!(at(7.0), Segment { index: 1, weight: 1.0 });
        assert_eq!(at(f64::INFINITY), Segment { index: 1, weight: 1.0 });
    }

    #[test]
    fn clamps_outside_the_grid_and_maps_nan_to_the_first_point() {
        let grid = Grid::new(vec![10.0, 20.0, 40.0]).expect("valid grid");
        let tables =
            vec![DMatrix::from_element(2, 2, 1.0), DMatrix::from_element(2, 2, 2.0), DMatrix::from_element(2, 2, 5.0)];
        for rho in [9.0, -1e300, f64::NEG_INFINITY, f64::NAN] {
            assert_eq!(grid.interp_matrix(&tables, rho), tables[0], "rho = {rho}");
        }
        for rho in [40.0, 41.0, 1e300, f64::INFINITY] {
            assert_eq!(grid.interp_matrix(&tables, rho), tables[2], "rho = {rho}");
        }
        let values = [1.0, 2.0, 5.0];
        assert_eq!(grid.interp_scalar(&values, 0.0), 1.0);
        assert_eq!(grid.interp_scalar(&values, 50.0), 5.0);
        assert_eq!(grid.interp_scalar(&values, f64::NAN), 1.0);
        // Hand-computed interior values: a quarter of the way from 20 to 40.
        assert_eq!(grid.interp_scalar(&values, 25.0), 2.75);
        let vectors = vec![
            DVector::from_vec(vec![0.0, 4.0]),
            DVector::from_vec(vec![2.0, 0.0]),
            DVector::from_vec(vec![6.0, 8.0]),
        ];
        assert_eq!(grid.interp_vector(&vectors, 15.0), DVector::from_vec(vec![1.0, 2.0]));
        assert_eq!(grid.interp_vector(&vectors, 99.0), vectors[2]);
    }

    #[test]
    #[should_panic(expected = "one table per grid point")]
    fn panics_on_missing_tables() {
        let grid = Grid::new(vec![0.0, 1.0, 2.0]).expect("valid grid");
        let _ = grid.interp_matrix(&[DMatrix::zeros(1, 1), DMatrix::zeros(1, 1)], 0.5);
    }

    #[test]
    #[should_panic(expected = "same shape")]
    fn panics_on_mismatched_table_shapes() {
        let grid = Grid::new(vec![0.0, 1.0]).expect("valid grid");
        let _ = grid.interp_matrix(&[DMatrix::zeros(1, 1), DMatrix::zeros(2, 1)], 0.5);
    }

    proptest! {
        #[test]
        fn exact_at_grid_points(
            (points, tables) in grid_points()
                .prop_flat_map(|points| { let n = points.len(); (Just(points), matrices(n, 2, 3)) })
        ) {
            let grid = Grid::new(points.clone()).expect("generated grid is valid");
            for (point, table) in points.iter().zip(&tables) {
                prop_assert_eq!(&grid.interp_matrix(&tables, *point), table);
            }
            let scalars: Vec<f64> = tables.iter().map(|t| t[(1, 2)]).collect();
            let vectors: Vec<DVector<f64>> = tables.iter().map(|t| t.column(1).into_owned()).collect();
            for (k, point) in points.iter().enumerate() {
                prop_assert_eq!(grid.interp_scalar(&scalars, *point), scalars[k]);
                prop_assert_eq!(&grid.interp_vector(&vectors, *point), &vectors[k]);
            }
        }

        /// Tables that are an affine function of rho are reproduced exactly for every rho in the grid.
        #[test]
        fn reproduces_affine_tables(
            points in grid_points(),
            offset in matrices(1, 3, 2),
            slope in matrices(1, 3, 2),
            fraction in 0.0f64..=1.0,
        ) {
            let grid = Grid::new(points.clone()).expect("generated grid is valid");
            let (first, last) = (points[0], points[points.len() - 1]);
            let rho = first + fraction * (last - first);
            let tables: Vec<DMatrix<f64>> =
                points.iter().map(|p| &offset[0] + &slope[0] * *p).collect();
            let expected = &offset[0] + &slope[0] * rho;
            let found = grid.interp_matrix(&tables, rho);
            let scale = offset[0].amax() + slope[0].amax() * first.abs().max(last.abs());
            prop_assert!((&found - &expected).amax() <= 1e-12 * scale.max(1.0),
                "found {} expected {}", found, expected);
        }

        /// Within one segment the interpolant is linear: the value at the midpoint of
        /// two rhos is the mean of their values, and it stays between the two end tables.
        #[test]
        fn linear_within_a_segment(
            (points, tables, segment) in grid_points().prop_flat_map(|points| {
                let n = points.len();
                (Just(points), matrices(n, 2, 2), 0..n - 1)
            }),
            t1 in 0.0f64..=1.0,
            t2 in 0.0f64..=1.0,
        ) {
            let grid = Grid::new(points.clone()).expect("generated grid is valid");
            let (left, right) = (points[segment], points[segment + 1]);
            let rho1 = left + t1 * (right - left);
            let rho2 = left + t2 * (right - left);
            let mid = 0.5 * (rho1 + rho2);
            let mean = (grid.interp_matrix(&tables, rho1) + grid.interp_matrix(&tables, rho2)) * 0.5;
            let at_mid = grid.interp_matrix(&tables, mid);
            let scale = tables[segment].amax().max(tables[segment + 1].amax()).max(1.0);
            // Rounding in rho − rho_i is amplified by |rho| / gap in the weight.
            let conditioning = 1.0 + (left.abs() + right.abs()) / (right - left);
            prop_assert!((&at_mid - &mean).amax() <= 1e-14 * conditioning * scale);
            for (k, value) in at_mid.iter().enumerate() {
                let (a, b) = (tables[segment][k], tables[segment + 1][k]);
                prop_assert!(value >= &(a.min(b) - 1e-12 * scale) && value <= &(a.max(b) + 1e-12 * scale));
            }
            let located = grid.locate(rho1);
            prop_assert!((0.0..=1.0).contains(&located.weight));
            let rebuilt = points[located.index]
                + located.weight * (points[located.index + 1] - points[located.index]);
            prop_assert!((rebuilt - rho1).abs() <= 1e-12 * (rho1.abs() + right - left));
        }
    }
}
