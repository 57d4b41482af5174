//! The f32 laws (`float = "f32"`): their agreement with the f64 laws within a rounding bound
//! derived from the computation itself, and the paper's tracking runs C1–C3 with an f32
//! controller driving the f64 plant.

mod common;

use backstep::prelude::*;
use backstep::sim::{ActuatorSemantics, SampledConfig, simulate_sampled_with_plant};
use backstep::trace::Event;
use backstep::{OutputBounds, SampledController, Sampling, Sinusoid, TrackingController};
use backstep_design::LawKind;
use backstep_eval::{Point, SignalValues, rounding_error_bounds};

#[backstep::plant(spec = "specs/paper.toml", float = "f32")]
#[derive(Clone, Copy, Debug)]
pub struct Paper32 {
    pub a: f32,
}

#[backstep::plant(spec = "specs/first_order.toml", float = "f32")]
pub struct FirstOrder32 {
    pub a: f32,
    pub b: f32,
}

#[backstep::plant(spec = "specs/third_order.toml", float = "f32")]
pub struct ThirdOrder32 {
    pub a: f32,
    pub b: f32,
    pub c: f32,
}

#[backstep::plant(spec = "specs/fourth_order.toml", float = "f32")]
pub struct FourthOrder32 {
    pub a: f32,
    pub b: f32,
    pub c: f32,
}

#[backstep::plant(spec = "specs/sixth_order.toml", float = "f32")]
pub struct SixthOrder32 {
    pub a: f32,
}

/// The unit roundoff of f32, 2^-24: every f32 operation is exact to within this relative
/// error, and every input rounded to f32 too.
const UNIT: f64 = f32::EPSILON as f64 / 2.0;

/// A fixed-size f32 array from f64 values, each rounded to nearest.
fn narrow<A: FloatArray<f32>>(values: &[f64]) -> A {
    let mut array = A::filled(0.0);
    for (slot, &v) in array.as_mut().iter_mut().zip(values) {
        *slot = v as f32;
    }
    array
}

fn actuator32(point: &Point) -> ActuatorParams<f32> {
    common::actuator(point).to()
}

fn widened(phi: &[f32], eta: &[f32], eta_dot: &[f32], scalars: [f32; 4]) -> SignalValues {
    let wide = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect();
    let [rho, u_c, v, v_dot] = scalars.map(f64::from);
    SignalValues {
        phi: wide(phi),
        eta: wide(eta),
        eta_dot: wide(eta_dot),
        rho,
        u_c,
        v,
        v_dot,
        theta_hat_dot: None,
    }
}

fn tracking32<P: TrackingLaw<N, f32>, const N: usize>(plant: &P, point: &Point) -> SignalValues {
    let x = SVector::<f32, N>::from_iterator(point.x.iter().map(|&v| v as f32));
    let s = plant.tracking(LawInputs {
        x: &x,
        u: point.u as f32,
        reference: &narrow(&point.y_d),
        gains: &narrow(&point.k),
        actuator: &actuator32(point),
    });
    let b = s.backstepping;
    widened(
        b.phi.as_slice(),
        b.eta.as_slice(),
        b.eta_dot.as_slice(),
        [b.rho, b.u_c, s.v, s.v_dot],
    )
}

fn constrained32<P: ConstrainedLaw<N, f32>, const N: usize>(
    plant: &P,
    point: &Point,
) -> SignalValues {
    let x = SVector::<f32, N>::from_iterator(point.x.iter().map(|&v| v as f32));
    let s = plant.constrained(
        LawInputs {
            x: &x,
            u: point.u as f32,
            reference: &narrow(&point.y_d),
            gains: &narrow(&point.k),
            actuator: &actuator32(point),
        },
        BarrierInputs {
            bounds: &OutputBounds {
                lower: narrow(&point.lo),
                upper: narrow(&point.hi),
            },
            delta: point.delta.expect("constrained points have delta") as f32,
        },
    );
    let b = s.backstepping;
    widened(
        b.phi.as_slice(),
        b.eta.as_slice(),
        b.eta_dot.as_slice(),
        [b.rho, b.u_c, s.w, s.w_dot],
    )
}

/// Every signal's entries, named, in one list.
fn entries(s: &SignalValues) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (name, values) in [("phi", &s.phi), ("eta", &s.eta), ("eta_dot", &s.eta_dot)] {
        for (i, v) in values.iter().enumerate() {
            out.push((format!("{name}_{}", i + 1), *v));
        }
    }
    for (name, v) in [
        ("rho", s.rho),
        ("u_c", s.u_c),
        ("v", s.v),
        ("v_dot", s.v_dot),
    ] {
        out.push((name.to_owned(), v));
    }
    out
}

/// The f32 signals against the f64 ones at one point: each difference within the running
/// error bound of the f32 computation at that point (see `Tape::rounding_bounds`).
///
/// Why this tolerance: |f32 - f64| <= |f32 - exact| + |f64 - exact|. The first is at most
/// the bound B to first order in u; the second is the same analysis at f64's unit roundoff,
/// B * 2^-29, negligible. B is a sum over the operations of u times the size of what each
/// combines, so it grows where terms cancel, as the f32 error does, and not with the
/// result's size. Terms of second order in u are below (k u)^2 for a chain of k operations,
/// about 1e-5 of B for the longest law here; the allowance 1.01 B covers them with room.
/// Returns the largest |f32 - f64| / B, to report how tight B is.
fn within_bound(what: &str, got: &SignalValues, want: &SignalValues, bound: &SignalValues) -> f64 {
    let mut worst: f64 = 0.0;
    for (((name, g), (_, w)), (_, b)) in entries(got)
        .into_iter()
        .zip(entries(want))
        .zip(entries(bound))
    {
        let difference = (g - w).abs();
        assert!(
            g.is_finite() && difference <= 1.01 * b,
            "{what}: {name}: f32 {g:e}, f64 {w:e}, difference {difference:e} above the rounding bound {b:e}"
        );
        if b > 0.0 {
            worst = worst.max(difference / b);
        }
    }
    worst
}

/// One law's f32 signals against its f64 ones at each point, within the bound; the largest
/// share of the bound used.
fn agreement<'a>(
    stem: &str,
    design: &backstep_design::Design,
    law: LawKind,
    points: impl Iterator<Item = &'a Point>,
    f32_law: impl Fn(&Point) -> SignalValues,
) -> f64 {
    let mut worst: f64 = 0.0;
    for (i, point) in points.enumerate() {
        let want = backstep_eval::evaluate_known_signals(design, law, point)
            .expect("the fixture point is in the domain");
        let bound = rounding_error_bounds(design, law, point, UNIT).expect("bound");
        let what = format!("{stem} {law:?} point {i}");
        worst = worst.max(within_bound(&what, &f32_law(point), &want, &bound));
    }
    worst
}

macro_rules! for_each_f32_plant {
    (|$plant:ident, $stem:ident| $body:block) => {{
        {
            let $plant = FirstOrder32::SPEC_DEFAULTS;
            let $stem = "first_order";
            $body
        }
        {
            let $plant = Paper32::SPEC_DEFAULTS;
            let $stem = "paper";
            $body
        }
        {
            let $plant = ThirdOrder32::SPEC_DEFAULTS;
            let $stem = "third_order";
            $body
        }
        {
            let $plant = FourthOrder32::SPEC_DEFAULTS;
            let $stem = "fourth_order";
            $body
        }
        {
            let $plant = SixthOrder32::SPEC_DEFAULTS;
            let $stem = "sixth_order";
            $body
        }
    }};
}

/// Both f32 laws of every spec agree with the f64 laws at every CasADi fixture point, within
/// the derived bound. The f64 laws agree with CasADi to 1e-10 (tests/casadi_fixtures.rs).
#[test]
fn f32_laws_agree_with_the_f64_laws_within_the_rounding_bound() {
    // The parameters of the f32 plants are the spec's values rounded to f32; the bound's
    // leaves are rounded once too, so the comparison is against the spec's exact values.
    for_each_f32_plant!(|plant32, stem| {
        let design = common::design(stem);
        let fixture = common::fixture(stem);
        let tracking = fixture.points.iter().map(|fp| &fp.point);
        let constrained = fixture.constrained_points.iter().map(|fp| &fp.point);
        let worst = agreement(stem, &design, LawKind::Tracking, tracking, |p| {
            tracking32(&plant32, p)
        })
        .max(agreement(
            stem,
            &design,
            LawKind::Constrained,
            constrained,
            |p| constrained32(&plant32, p),
        ));
        // The bound is a bound, not an estimate; the measured errors use a part of it. A
        // worst ratio of zero would mean the f32 code computed in f64.
        assert!(worst > 0.0, "{stem}: the f32 laws agree exactly with f64");
        eprintln!("{stem}: largest |f32 - f64| / bound = {worst:.3}");
    });
}

/// The bound is not vacuous: at the paper's fixture points it keeps u_c's f32 error within
/// 1e-5 of u_c's size, so the test above fails on an f32 law that is wrong by more.
#[test]
fn the_rounding_bound_is_tight_enough_to_mean_something() {
    let design = common::design("paper");
    for fp in &common::fixture("paper").points {
        let value = backstep_eval::evaluate_known_signals(&design, LawKind::Tracking, &fp.point)
            .expect("in the domain");
        let bound =
            rounding_error_bounds(&design, LawKind::Tracking, &fp.point, UNIT).expect("bound");
        assert!(
            bound.u_c <= 1e-5 * value.u_c.abs().max(1.0),
            "u_c {:e}: bound {:e}",
            value.u_c,
            bound.u_c
        );
    }
}

/// The paper's reference y_d = 0.2 + 0.3 sin t, in f32.
const REFERENCE32: Sinusoid<f32> = Sinusoid {
    offset: 0.2,
    amplitude: 0.3,
    frequency: 1.0,
    phase: 0.0,
};

fn controller32() -> SampledController<TrackingController<Paper32, Sinusoid<f32>, 2, f32>, 2> {
    let law = TrackingController::new(
        Paper32::SPEC_DEFAULTS,
        REFERENCE32,
        [2.0; 3],
        common::ACTUATOR.to(),
    )
    .expect("valid");
    SampledController::new(
        law,
        Sampling {
            period: 1e-3,
            xi: 1000.0,
        },
    )
    .expect("valid")
}

/// C1–C3 in sampled time, in both semantics, with the f32 controller and the f64 plant: u stays
/// strictly inside its bounds (inside Theorem 1's interval, which the f32 controller computes
/// itself), the output tracks to 1e-3, and the run follows the f64 controller's closely.
#[test]
fn an_f32_controller_keeps_the_input_bound_and_tracks_on_the_f64_plant() {
    let truth = common::Paper::SPEC_DEFAULTS;
    for semantics in [ActuatorSemantics::Physical, ActuatorSemantics::Filter] {
        for x0 in [[0.0, 0.0], [-0.35, 0.25], [1.25, -0.15]] {
            let mut controller = controller32();
            // Theorem 1's interval as the f32 controller computes it, and exactly (in f64,
            // for the same constants): the physical actuator follows the exact flow, the
            // filter's f32 step keeps inside its own rounded bracket.
            let single = controller.input_interval().widen();
            let exact = controller
                .law()
                .actuator()
                .widen()
                .theorem1_interval(1000.0);
            let (lo, hi) = (single.lo.min(exact.lo), single.hi.max(exact.hi));
            assert!(-0.5 < lo && hi < 0.75);
            let config = SampledConfig {
                actuator: semantics,
                record_every: 1,
                ..SampledConfig::new(20.0)
            };
            let run =
                simulate_sampled_with_plant(&mut controller, &truth, SVector::from(x0), &config)
                    .expect("runs");
            let what = format!("{semantics:?} {x0:?}");
            assert!(
                !run.summary
                    .events
                    .iter()
                    .any(|e| matches!(e, Event::Refused { .. })),
                "{what}: {:?}",
                run.summary.events
            );
            assert!(run.summary.u_within_bounds, "{what}");
            assert!(
                -0.5 < run.summary.u_lowest && run.summary.u_highest < 0.75,
                "{what}: u in [{}, {}]",
                run.summary.u_lowest,
                run.summary.u_highest
            );
            for r in &run.trace.records {
                assert!(
                    r.u >= lo && r.u <= hi,
                    "{what}: u = {} outside [{lo}, {hi}] at t = {}",
                    r.u,
                    r.t
                );
            }
            assert!(
                run.summary.err_final < 1e-3,
                "{what}: |e(T)| = {}",
                run.summary.err_final
            );

            // The same run with the f64 controller: the outputs stay close all along.
            let mut reference = SampledController::new(
                common::paper_law(),
                Sampling {
                    period: 1e-3,
                    xi: 1000.0,
                },
            )
            .expect("valid");
            let wide =
                simulate_sampled_with_plant(&mut reference, &truth, SVector::from(x0), &config)
                    .expect("runs");
            let gap = run
                .trace
                .records
                .iter()
                .zip(&wide.trace.records)
                .map(|(a, b)| (a.y() - b.y()).abs())
                .fold(0.0, f64::max);
            eprintln!("{what}: largest |y_f32 - y_f64| = {gap:e}");
            // Rounding y to f32 alone moves it by 2^-24 |y|, about 3e-8 here; the loop carries
            // such errors along, and the measured gap is about 1e-6 (filter) or 5e-7 (physical).
            assert!(gap < 1e-5, "{what}: the f32 run departs by {gap}");
        }
    }
}

/// u_c's relative rounding bound in f32 at `point`.
fn relative_bound(design: &backstep_design::Design, law: LawKind, point: &Point) -> f64 {
    let value = backstep_eval::evaluate_known_signals(design, law, point).expect("in the domain");
    let bound = rounding_error_bounds(design, law, point, UNIT).expect("bound");
    bound.u_c / value.u_c.abs()
}

/// Where f32 loses, as docs/firmware.md says: u_c's relative rounding bound grows with the gains
/// (the law's terms grow with their products while u_c is what is left between them) and
/// as the output nears a barrier bound (W and its derivatives grow as 1 / margin).
#[test]
fn f32_accuracy_degrades_with_the_gains_and_near_a_barrier() {
    let design = common::design("paper");
    let base = common::fixture("paper").constrained_points[0].point.clone();

    let mut by_gain = Vec::new();
    for scale in [1.0, 10.0, 100.0] {
        let mut point = base.clone();
        point.k.iter_mut().for_each(|k| *k *= scale);
        by_gain.push(relative_bound(&design, LawKind::Tracking, &point));
    }
    let mut by_margin = Vec::new();
    for margin in [1e-1, 1e-2, 1e-3] {
        let mut point = base.clone();
        point.x[0] = point.hi[0] - margin;
        by_margin.push(relative_bound(&design, LawKind::Constrained, &point));
    }
    eprintln!("u_c's relative f32 bound, gains x1, x10, x100: {by_gain:?}");
    eprintln!("u_c's relative f32 bound, margin 0.1, 0.01, 0.001: {by_margin:?}");
    assert!(by_gain.windows(2).all(|w| w[1] > w[0]), "{by_gain:?}");
    assert!(by_margin.windows(2).all(|w| w[1] > w[0]), "{by_margin:?}");
}

/// The paper's scenario `file`, pointed at the f32 spec (specs/paper.toml with `float =
/// "f32"`, written into `dir`), with a `[certify]` table.
fn f32_scenario(dir: &std::path::Path, file: &str, certify: &str) -> backstep_studio::Scenario {
    use backstep_studio::{Purpose, Scenario};
    let root = common::root();
    let spec = std::fs::read_to_string(root.join("specs/paper.toml")).expect("spec");
    let spec_path = dir.join("paper32.toml");
    std::fs::write(&spec_path, format!("float = \"f32\"\n{spec}")).expect("writes");
    let text = std::fs::read_to_string(root.join(file)).expect("scenario");
    let text = text.replace("\"../specs/paper.toml\"", "\"paper32.toml\"");
    let text = format!("{text}\n[certify]\n{certify}\n");
    let path = dir.join("scenario.toml");
    // A run refuses the f32 spec; a certification takes it.
    assert!(Scenario::from_toml(&text, &path).is_err());
    Scenario::from_toml_for(&text, &path, Purpose::Certify).unwrap_or_else(|e| panic!("{e}"))
}

/// A point of the unit cube in `d` dimensions: the i-th of the additive recurrence with the
/// generalised golden ratio (Roberts' R_d sequence), evenly spread and deterministic.
fn spread(i: usize, d: usize) -> Vec<f64> {
    // phi_d, the root > 1 of x^(d+1) = x + 1, by fixed-point iteration.
    let phi = (0..64).fold(2.0f64, |x, _| (1.0 + x).powf(1.0 / (d as f64 + 1.0)));
    (1..=d)
        .map(|k| (0.5 + (i as f64 + 1.0) * phi.powi(-(k as i32))).fract())
        .collect()
}

/// `backstep certify` on an f32 spec bounds the f32 law's rounding over the box: at 10^4
/// points of the certified box, the generated f32 code (an independent implementation of
/// the law, compiled by the macro) is within the certified bound of the f64 law, and the
/// running error bound at each point (the analysis the tests above hold to the f32 code)
/// never exceeds it. The interval form bounds the point form's supremum over the box, so
/// the test also holds it within a stated factor of the largest point bound found (the
/// factors docs/certify.md gives).
#[test]
fn certify_bounds_the_f32_laws_rounding_over_the_box() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The f32 design: its schedule is the f32 code's, which may differ from the f64 one's.
    let spec = std::fs::read_to_string(common::root().join("specs/paper.toml")).expect("spec");
    let design =
        backstep_design::design_from_toml(&format!("float = \"f32\"\n{spec}"), "paper32.toml")
            .expect("designs");
    let plant32 = Paper32::SPEC_DEFAULTS;
    for (file, certify, law, most) in [
        (
            "scenarios/paper_tracking.toml",
            "x = [[-0.5, 1.5], [-1.0, 1.0]]",
            LawKind::Tracking,
            1.5, // measured 1.22
        ),
        (
            "scenarios/paper_constant_bounds.toml",
            "x = [[0.1, 0.11], [0.0, 0.01]]\nu = [0.0, 0.01]\nt = [0.0, 20.0]",
            LawKind::Constrained,
            4.5, // measured 3.7: the barrier terms' enclosures need smaller boxes
        ),
    ] {
        let scenario = f32_scenario(dir.path(), file, certify);
        let config = backstep_studio::CertifyTable::from_scenario(&scenario).expect("table");
        let outcome =
            backstep_studio::certify_scenario(&scenario, &config, &backstep_studio::Silent, None)
                .expect("runs");
        let certificate = &outcome.certificate;
        assert_eq!(
            certificate.status,
            backstep_studio::Status::Certified,
            "{file}"
        );
        let rounding = certificate
            .f32
            .expect("an f32 spec's certificate bounds its rounding");
        assert!(rounding.in_range, "{file}");
        assert_eq!(rounding.unit_roundoff, UNIT);
        let certified = rounding.uc_error_bound.expect("a finite bound");
        let n = scenario.order();
        let whole = config.region.sides();
        let u_range = config.region.input(0);
        let (mut largest_point_bound, mut largest_error) = (0.0f64, 0.0f64);
        for i in 0..10_000 {
            let mut p: Vec<f64> = spread(i, n + 2)
                .iter()
                .zip(whole)
                .map(|(s, e)| e.lo + s * (e.hi - e.lo))
                .collect();
            // Half the points with u at an end of its range, where the command and its
            // rounding peak (as 1/h(u)).
            match i % 4 {
                0 => p[n] = u_range.lo,
                1 => p[n] = u_range.hi,
                _ => {}
            }
            let t = p[n + 1];
            let jet = |s: &backstep_studio::Signal| -> Vec<f64> {
                (0..n + 2).map(|k| s.derivative(t, k)).collect()
            };
            let a = scenario.actuator();
            let (lo, hi, delta) = match scenario.bounds() {
                Some(b) => (jet(&b.lower), jet(&b.upper), Some(b.delta)),
                None => (Vec::new(), Vec::new(), None),
            };
            let point = Point {
                x: p[..n].to_vec(),
                u: p[n],
                y_d: jet(scenario.reference()),
                lo,
                hi,
                k: scenario.gains().to_vec(),
                p1: a.p1,
                p2: a.p2,
                u_min: a.u_min,
                u_max: a.u_max,
                delta,
                theta_hat: None,
                adaptation: None,
            };
            let exact = backstep_eval::evaluate_known_signals(&design, law, &point)
                .expect("a certified box's point is in the domain")
                .u_c;
            let single = match law {
                LawKind::Tracking => tracking32(&plant32, &point),
                LawKind::Constrained => constrained32(&plant32, &point),
            }
            .u_c;
            let error = (single - exact).abs();
            let at_point = rounding_error_bounds(&design, law, &point, UNIT)
                .expect("bound")
                .u_c;
            // The same 1.01 allowance for second-order terms as `within_bound`.
            assert!(
                single.is_finite() && error <= 1.01 * certified,
                "{file} point {p:?}: |f32 - f64| = {error:e} above the certified {certified:e}"
            );
            assert!(
                at_point <= certified,
                "{file} point {p:?}: the bound at the point {at_point:e} above the certified {certified:e}"
            );
            largest_point_bound = largest_point_bound.max(at_point);
            largest_error = largest_error.max(error);
        }
        let factor = certified / largest_point_bound;
        eprintln!(
            "{file}: certified |u_c error| <= {certified:e}, {factor:.3} times the largest bound at a point, {:.3} times the largest error seen",
            certified / largest_error
        );
        assert!(
            factor < most,
            "{file}: the certified bound is {factor:.2} times the largest at a point"
        );
    }
}
