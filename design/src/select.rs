//! Choosing, law by law, the derivative strategy whose emitted code costs least.
//!
//! It sits apart from the recursion (`design.rs`) because it reads what the recursion's
//! output schedules to (`schedule`), which in turn reads designs: here, both are inputs.

#[cfg(doc)]
use crate::calculus::ForwardTangent;
use crate::calculus::{JetForm, TaylorMode};
use crate::design::{Design, DesignError};
use crate::model::Model;
use crate::schedule::Function;
use crate::signal::LawKind;

impl Design {
    /// Runs the design, each law with the derivative strategy whose schedule costs least by
    /// the cost model (`schedule/cost.rs`: operations weighed by their measured cost on the
    /// host), among [`STRATEGIES`]: Taylor mode over derivatives, and over Taylor
    /// coefficients.
    ///
    /// Why both: each form of the jets saves what the other pays for (see [`JetForm`]), and
    /// which saves more depends on the spec: derivatives win at low order, coefficients at
    /// high order. Both compute the same functions (the CasADi fixtures and the Lyapunov
    /// identity hold each), so the choice is the emitted code's size only. Forward tangents
    /// ([`ForwardTangent`]) are not a candidate: on every spec here they give more
    /// operations than either form. A strategy whose design outgrows the node limit leaves
    /// the choice to the other; ties go to the first, so the choice is deterministic.
    pub fn new(model: Model) -> Result<Design, DesignError> {
        let mut designs = Vec::with_capacity(STRATEGIES.len());
        let mut too_large = None;
        for strategy in STRATEGIES {
            match Design::with_strategy(model.clone(), &mut TaylorMode::new(strategy)) {
                Ok(design) => designs.push((strategy, design)),
                Err(error @ DesignError::TooLarge { .. }) => too_large = Some(error),
                Err(error) => return Err(error),
            }
        }
        let best = |law| {
            designs
                .iter()
                .min_by_key(|(_, design)| law_cost(design, law))
                .map(|(strategy, _)| *strategy)
        };
        let (Some(tracking), Some(constrained)) =
            (best(LawKind::Tracking), best(LawKind::Constrained))
        else {
            return Err(too_large.unwrap_or_else(|| {
                DesignError::Internal("no derivative strategy to design with".to_owned())
            }));
        };
        let design = if tracking == constrained
            && let Some(index) = designs.iter().position(|(s, _)| *s == tracking)
        {
            designs.swap_remove(index).1
        } else {
            Design::with_strategies(
                model,
                &mut TaylorMode::new(tracking),
                &mut TaylorMode::new(constrained),
            )?
        };
        Ok(design)
    }
}

/// The strategies [`Design::new`] chooses from, in the order ties are broken.
pub const STRATEGIES: [JetForm; 2] = [JetForm::Derivatives, JetForm::Coefficients];

/// The cost of a law's emitted body, by the cost model.
fn law_cost(design: &Design, law: LawKind) -> u64 {
    Function::Law(law).schedule(design).body.total_cost()
}
