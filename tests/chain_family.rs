//! The chain family of the performance issue (specs/chain2.toml … chain12.toml): its
//! generated code against the CasADi fixtures, and the operation counts the issue sets.

mod common;

use backstep_design::{Design, ForwardTangent, LawKind, Model, Spec};

/// Every generated signal agrees with CasADi to this relative tolerance, as for every spec.
const TOLERANCE: f64 = 1e-10;

/// Generates each chain's plant, and `for_each_chain!`, which runs a body once per chain
/// with `$plant` its plant and `$stem` its spec's file stem. `$d` is a `$`, so that the
/// inner macro can have metavariables of its own.
macro_rules! chains {
    ($d:tt $($file_stem:tt $spec:tt => $name:ident),* $(,)?) => {
        $(
            #[backstep::plant(spec = $spec)]
            pub struct $name;
        )*

        macro_rules! for_each_chain {
            (|$d plant:ident, $d stem:ident| $d body:block) => {{
                $({
                    let $d plant = $name;
                    let $d stem = $file_stem;
                    $d body
                })*
            }};
        }
    };
}

chains! {
    $
    "chain2" "specs/chain2.toml" => Chain2,
    "chain3" "specs/chain3.toml" => Chain3,
    "chain4" "specs/chain4.toml" => Chain4,
    "chain5" "specs/chain5.toml" => Chain5,
    "chain6" "specs/chain6.toml" => Chain6,
    "chain7" "specs/chain7.toml" => Chain7,
    "chain8" "specs/chain8.toml" => Chain8,
    "chain9" "specs/chain9.toml" => Chain9,
    "chain10" "specs/chain10.toml" => Chain10,
    "chain11" "specs/chain11.toml" => Chain11,
    "chain12" "specs/chain12.toml" => Chain12,
}

/// The generated code of every chain, both laws, at every fixture point; and the
/// command-only entry points give the whole law's u_c bit for bit.
#[test]
fn generated_chain_laws_match_casadi() {
    for_each_chain!(|plant, stem| {
        common::assert_generated_laws_match_fixture(&plant, stem, TOLERANCE);
        let fixture = common::fixture(stem);
        for (i, fp) in fixture.points.iter().enumerate() {
            let whole = common::generated_signals(&plant, &fp.point).u_c;
            let lean = common::command_only(&plant, &fp.point, LawKind::Tracking);
            assert_eq!(lean.to_bits(), whole.to_bits(), "{stem} point {i}");
        }
        for (i, fp) in fixture.constrained_points.iter().enumerate() {
            let whole = common::generated_constrained(&plant, &fp.point).u_c;
            let lean = common::command_only(&plant, &fp.point, LawKind::Constrained);
            assert_eq!(
                lean.to_bits(),
                whole.to_bits(),
                "{stem} constrained point {i}"
            );
        }
    });
}

/// The Taylor-mode jet probe's operation counts for the tracking u_c, n = 2..12: the
/// performance issue's targets, and below CasADi's (SX with cse) at every order.
const PROBE: [usize; 11] = [104, 210, 376, 616, 944, 1374, 1920, 2596, 3416, 4394, 5544];

/// Operations of u_c in one law's body.
fn uc_operations(design: &Design, law: LawKind) -> usize {
    backstep_design::law_schedule(design, law)
        .operations_of("u_c")
        .expect("u_c is reported")
}

/// The targets: the tracking u_c at or below the probe's count at every order, so at
/// or below CasADi's too; and the constrained law no worse relative to its tracking law than
/// when the issue was filed, when both laws were designed with forward tangents.
#[test]
fn chain_family_meets_the_operation_targets() {
    for (n, probe) in common::CHAIN_ORDERS.zip(PROBE) {
        let stem = format!("chain{n}");
        let design = common::design(&stem);
        let fixture = common::fixture(&stem);
        let tracking = uc_operations(&design, LawKind::Tracking);
        let constrained = uc_operations(&design, LawKind::Constrained);
        assert!(
            tracking <= probe,
            "{stem}: tracking u_c takes {tracking} operations, the target is {probe}"
        );
        assert!(
            probe <= fixture.casadi_uc_operations,
            "{stem}: the probe's {probe} above CasADi's {}",
            fixture.casadi_uc_operations
        );
        let path = common::root().join("specs").join(format!("{stem}.toml"));
        let text = std::fs::read_to_string(path).expect("spec reads");
        let spec = Spec::from_toml(&text, &stem, proc_macro2::Span::call_site()).expect("parses");
        let before = Design::with_strategy(
            Model::from_spec(&spec).expect("valid"),
            &mut ForwardTangent::default(),
        )
        .expect("designs");
        let (before_tracking, before_constrained) = (
            uc_operations(&before, LawKind::Tracking),
            uc_operations(&before, LawKind::Constrained),
        );
        // constrained / tracking <= before_constrained / before_tracking, in integers.
        assert!(
            constrained * before_tracking <= before_constrained * tracking,
            "{stem}: constrained {constrained} over tracking {tracking}, against \
             {before_constrained} over {before_tracking} with forward tangents"
        );
    }
}
