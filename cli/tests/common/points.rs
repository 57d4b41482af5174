//! Points of a scenario's certified box for the certification's tests: the law at points by
//! the batch evaluator, random points of the box's boundary, and the invariant level held to
//! V there.

use backstep_eval::{Batch, BatchValues, Enclosure, Input};
use backstep_runtime::Reference;
use backstep_studio::{CertifyTable, Outcome, Scenario};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// The law's signals at points (x_1..x_n, u, t, and an adaptive scenario's theta_hat), by the
/// batch evaluator (every point checked by the runtime's rules): an implementation apart
/// from the certification's tapes over boxes.
pub fn evaluate_at(scenario: &Scenario, points: &[Vec<f64>]) -> BatchValues {
    try_evaluate_at(scenario, points)
        .unwrap_or_else(|e| panic!("a certified box holds a point where the law fails: {e}"))
}

/// [`evaluate_at`], the evaluator's refusal returned.
pub fn try_evaluate_at(
    scenario: &Scenario,
    points: &[Vec<f64>],
) -> Result<BatchValues, backstep_eval::BatchError> {
    let n = scenario.order();
    let (mut x, mut u, mut y_d, mut lo, mut hi, mut delta) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut theta_hat = vec![];
    for p in points {
        let t = p[n + 1];
        x.extend(&p[..n]);
        theta_hat.extend(&p[n + 2..]);
        u.push(p[n]);
        y_d.extend((0..n + 2).map(|k| scenario.reference().derivative(t, k)));
        if let Some(b) = scenario.bounds() {
            lo.extend((0..n + 2).map(|k| b.lower.derivative(t, k)));
            hi.extend((0..n + 2).map(|k| b.upper.derivative(t, k)));
            delta.push(b.delta);
        }
    }
    fn per_point(v: &[f64]) -> Input<'_> {
        if v.is_empty() {
            Input::none()
        } else {
            Input::per_point(v)
        }
    }
    let a = scenario.actuator();
    let batch = Batch {
        points: points.len(),
        x: Input::per_point(&x),
        u: Input::per_point(&u),
        y_d: Input::per_point(&y_d),
        lo: per_point(&lo),
        hi: per_point(&hi),
        k: Input::shared(scenario.gains()),
        p1: Input::shared(std::slice::from_ref(&a.p1)),
        p2: Input::shared(std::slice::from_ref(&a.p2)),
        u_min: Input::shared(std::slice::from_ref(&a.u_min)),
        u_max: Input::shared(std::slice::from_ref(&a.u_max)),
        delta: per_point(&delta),
        theta_hat: per_point(&theta_hat),
        adaptation: scenario
            .adaptation()
            .map_or_else(Input::none, |a| Input::shared(&a.gains)),
    };
    scenario
        .tapes()
        .evaluate_batch(scenario.law(), &batch, scenario.params())
}

/// V (W for the barrier law) at points (x_1..x_n, u, t), by [`evaluate_at`].
pub fn lyapunov_at(scenario: &Scenario, points: &[Vec<f64>]) -> Vec<f64> {
    let values = evaluate_at(scenario, points);
    (0..points.len())
        .map(|p| values.get(p, "v", 0).expect("v") + estimates_part(scenario, &points[p]))
        .collect()
}

/// An adaptive scenario's estimates' part of V at a point, 1/2 sum (theta_j - theta_hat_j)^2
/// / gamma_j at the scenario's truth, in closed form (0 for a known plant's law): the
/// evaluator's v is the z part alone.
pub fn estimates_part(scenario: &Scenario, point: &[f64]) -> f64 {
    let Some(adaptation) = scenario.adaptation() else {
        return 0.0;
    };
    let n = scenario.order();
    (point[n + 2..].iter())
        .zip(scenario.true_unknowns())
        .zip(&adaptation.gains)
        .map(|((theta_hat, theta), gamma)| 0.5 * (theta - theta_hat).powi(2) / gamma)
        .sum()
}

pub fn uniform(rng: &mut ChaCha8Rng, e: Enclosure) -> f64 {
    let f = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    e.lo + (e.hi - e.lo) * f
}

/// `count` random points of the boundary of the table's box over its horizon: a face held
/// at one end of a side in (x, u, theta_hat), the other coordinates and t uniform; for the
/// barrier law, only the points in the band with the margin, and points of the band's edges.
pub fn boundary_points(scenario: &Scenario, table: &CertifyTable, count: usize) -> Vec<Vec<f64>> {
    let n = scenario.order();
    let region = &table.region;
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let mut points = Vec::with_capacity(count);
    while points.len() < count {
        let mut p: Vec<f64> = region
            .sides()
            .iter()
            .map(|&e| uniform(&mut rng, e))
            .collect();
        // The sides with faces: x and u, then the estimates (t's ends are the horizon's).
        let sides: Vec<usize> = (0..=n).chain(n + 2..region.sides().len()).collect();
        let faces = if scenario.bounds().is_some() {
            2 * sides.len() + 2
        } else {
            2 * sides.len()
        };
        let face = (rng.next_u64() % faces as u64) as usize;
        let t = p[n + 1];
        if face < 2 * sides.len() {
            let side = sides[face / 2];
            let e = region.sides()[side];
            p[side] = if face.is_multiple_of(2) { e.lo } else { e.hi };
        } else if let Some(b) = scenario.bounds() {
            let m = table.output_margin;
            p[0] = if face.is_multiple_of(2) {
                b.lower.value(t) + m
            } else {
                b.upper.value(t) - m
            };
            if !region.state(0).contains(p[0]) {
                continue;
            }
        }
        if let Some(b) = scenario.bounds() {
            let m = table.output_margin;
            if !(b.lower.value(t) + m <= p[0] && p[0] <= b.upper.value(t) - m) {
                continue;
            }
        }
        points.push(p);
    }
    points
}

/// The level, held to V at `count` random points of the boundary: never above any of them,
/// never above the smallest V the search saw. Returns the level and the smallest V found.
pub fn assert_level_sound(
    scenario: &Scenario,
    table: &CertifyTable,
    outcome: &Outcome,
    count: usize,
) -> (f64, f64) {
    let invariant = &outcome.certificate.invariant;
    let level = invariant.level.expect("a level where the law certifies");
    let seen = invariant.boundary_min_seen.expect("V seen on the boundary");
    assert!(
        level <= seen,
        "level {level} above the smallest V seen, {seen}"
    );
    let points = boundary_points(scenario, table, count);
    let values = lyapunov_at(scenario, &points);
    let mut least = f64::INFINITY;
    for (p, v) in points.iter().zip(&values) {
        assert!(
            *v >= level,
            "V = {v} < level {level} at the boundary point {p:?}"
        );
        least = least.min(*v);
    }
    (level, least)
}
