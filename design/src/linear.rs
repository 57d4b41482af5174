//! Square linear algebra on the DAG: the solves, products and determinants of the block
//! strict-feedback laws (docs/mimo.md), where the single-input law divides by g_i.
//!
//! A solve is Gaussian elimination whose pivots are chosen at run time: before column k is
//! eliminated, each lower row's entry is compared with the pivot's by their squares, and a
//! `select` swaps the two rows where the lower one is larger. So the law divides by a pivot
//! only as small as partial pivoting's, which is zero only where the matrix is singular: a
//! rotation (the ship's R(psi)) has cos(psi) = 0 at psi = pi/2 (6e-17 in floats), where
//! elimination without pivoting would divide by it and lose every digit though R is regular
//! (eval/tests/block.rs, `the_ships_law_is_defined_at_a_heading_of_a_quarter_turn`, misses
//! the identity by 1e50 without the pivots). The elimination is exact calculus too:
//! the design differentiates through it (selects differentiate branch by branch), so every
//! E_i' is the exact derivative of the E_i the law computes. Its operations grow as m^3 per
//! solve; with m = 1 it is the one division of the single-input law.

use crate::dag::{Graph, Id};

/// A square matrix of nodes, row-major: entry (r, c) at `r * m + c`.
///
/// Invariant: `entries.len() == m * m`, m >= 1.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Matrix {
    m: usize,
    entries: Vec<Id>,
}

impl Matrix {
    /// A matrix from its rows, each m entries.
    pub fn from_rows(rows: Vec<Vec<Id>>) -> Matrix {
        let m = rows.len();
        debug_assert!(m >= 1 && rows.iter().all(|row| row.len() == m), "square");
        Matrix {
            m,
            entries: rows.into_iter().flatten().collect(),
        }
    }

    /// The width m.
    pub fn size(&self) -> usize {
        self.m
    }

    /// Entry (r, c).
    pub fn at(&self, r: usize, c: usize) -> Id {
        self.entries[r * self.m + c]
    }

    /// Every entry, row-major.
    pub fn entries(&self) -> &[Id] {
        &self.entries
    }

    /// Row r.
    pub fn row(&self, r: usize) -> &[Id] {
        &self.entries[r * self.m..(r + 1) * self.m]
    }

    /// The transpose.
    pub fn transpose(&self) -> Matrix {
        let m = self.m;
        Matrix {
            m,
            entries: (0..m * m).map(|k| self.at(k % m, k / m)).collect(),
        }
    }

    /// The product with a vector.
    pub fn times(&self, graph: &mut Graph, x: &[Id]) -> Vec<Id> {
        debug_assert_eq!(x.len(), self.m);
        (0..self.m)
            .map(|r| {
                let terms: Vec<Id> = (0..self.m)
                    .map(|c| graph.mul(self.at(r, c), x[c]))
                    .collect();
                graph.add_all(&terms)
            })
            .collect()
    }

    /// The product with another matrix of the same size.
    pub fn times_matrix(&self, graph: &mut Graph, other: &Matrix) -> Matrix {
        let m = self.m;
        let rows = (0..m)
            .map(|r| {
                (0..m)
                    .map(|c| {
                        let terms: Vec<Id> = (0..m)
                            .map(|k| graph.mul(self.at(r, k), other.at(k, c)))
                            .collect();
                        graph.add_all(&terms)
                    })
                    .collect()
            })
            .collect();
        Matrix::from_rows(rows)
    }

    /// The solution X of `self X = B` for each column B of `columns`, by elimination with
    /// pivots chosen at run time (the module's comment).
    pub fn solve(&self, graph: &mut Graph, columns: &[Vec<Id>]) -> Vec<Vec<Id>> {
        let m = self.m;
        let width = m + columns.len();
        // The augmented rows [A | B].
        let mut rows: Vec<Vec<Id>> = (0..m)
            .map(|r| {
                let mut row = self.row(r).to_vec();
                row.extend(columns.iter().map(|column| column[r]));
                debug_assert_eq!(row.len(), width);
                row
            })
            .collect();
        let mut pivots = Vec::with_capacity(m);
        for k in 0..m {
            for i in k + 1..m {
                swap_if_larger(graph, &mut rows, k, i);
            }
            // One reciprocal per pivot, shared by the rows below and the back substitution;
            // m = 1 divides once instead (below), so it builds none.
            if m == 1 {
                break;
            }
            let pivot = rows[k][k];
            let inverse = graph.powi(pivot, -1);
            for i in k + 1..m {
                let below = rows[i][k];
                if graph.is_zero(below) {
                    continue;
                }
                let factor = graph.mul(below, inverse);
                let pivot_row = rows[k].clone();
                for (entry, &above) in rows[i].iter_mut().zip(&pivot_row).skip(k + 1) {
                    let scaled = graph.mul(factor, above);
                    *entry = graph.sub(*entry, scaled);
                }
            }
            pivots.push(inverse);
        }
        // Back substitution, column by column of B.
        (0..columns.len())
            .map(|b| {
                let mut x = vec![graph.constant(0.0); m];
                for k in (0..m).rev() {
                    let mut terms = vec![rows[k][m + b]];
                    for c in k + 1..m {
                        let known = graph.mul(rows[k][c], x[c]);
                        terms.push(graph.neg(known));
                    }
                    let numerator = graph.add_all(&terms);
                    x[k] = if m == 1 {
                        // The single-input law's one division, node for node.
                        graph.div(numerator, rows[k][k])
                    } else {
                        graph.mul(numerator, pivots[k])
                    };
                }
                x
            })
            .collect()
    }

    /// The determinant, by Laplace expansion along the rows with each minor of the lower
    /// rows shared (m 2^m products): for the check that a matrix is not identically
    /// singular, never for the law.
    pub fn determinant(&self, graph: &mut Graph) -> Id {
        let m = self.m;
        // minor[mask]: the determinant of rows m - popcount(mask).. and the columns in mask.
        let mut minor: Vec<Option<Id>> = vec![None; 1 << m];
        minor[0] = Some(graph.constant(1.0));
        for mask in 1usize..(1 << m) {
            let row = m - mask.count_ones() as usize;
            let mut terms = Vec::new();
            let mut sign = 1.0;
            for c in 0..m {
                if mask & (1 << c) == 0 {
                    continue;
                }
                let rest = minor[mask & !(1 << c)].unwrap_or_else(|| graph.constant(0.0));
                let product = graph.mul(self.at(row, c), rest);
                terms.push(graph.scale(sign, product));
                sign = -sign;
            }
            minor[mask] = Some(graph.add_all(&terms));
        }
        minor[(1 << m) - 1].unwrap_or_else(|| graph.constant(0.0))
    }
}

/// Partial pivoting, decided at run time: rows k and i trade places where |a_ik| > |a_kk|
/// (compared by squares). A structural zero below never swaps; a constant pair decides now.
fn swap_if_larger(graph: &mut Graph, rows: &mut [Vec<Id>], k: usize, i: usize) {
    let (pivot, below) = (rows[k][k], rows[i][k]);
    if graph.is_zero(below) {
        return;
    }
    let below_sq = graph.powi(below, 2);
    let pivot_sq = graph.powi(pivot, 2);
    let larger = graph.sub(below_sq, pivot_sq);
    if let Some(c) = graph.as_const(larger) {
        if c > 0.0 {
            rows.swap(k, i);
        }
        return;
    }
    for c in k..rows[k].len() {
        let (upper, lower) = (rows[k][c], rows[i][c]);
        rows[k][c] = graph.select(larger, lower, upper);
        rows[i][c] = graph.select(larger, upper, lower);
    }
}
