//! Choosing, law by law, the derivative strategy and the form of the divisions that cost least.
//!
//! It sits apart from the recursion (`design.rs`) because it reads what the recursion's
//! output schedules to (`schedule`), which in turn reads designs: here, both are inputs.

#[cfg(doc)]
use crate::calculus::ForwardTangent;
use crate::calculus::{JetForm, TaylorMode};
use crate::design::{Design, DesignError};
use crate::float::FloatType;
use crate::model::Model;
use crate::schedule::Function;
use crate::share::share_reciprocals;
use crate::signal::LawKind;

impl Design {
    /// Runs the design, each law with the derivative strategy whose schedule costs least by
    /// the cost model (`schedule/cost.rs`: operations weighed by their measured cost on the
    /// host), among [`STRATEGIES`]: Taylor mode over derivatives, and over Taylor
    /// coefficients; then shares one reciprocal among the tracking law's divisions
    /// (`share.rs`) where that costs less.
    ///
    /// Why both: each form of the jets saves what the other pays for (see [`JetForm`]), and
    /// which saves more depends on the spec: derivatives win at low order, coefficients at
    /// high order. Both compute the same functions (the CasADi fixtures and the Lyapunov
    /// identity hold each), so the choice is the emitted code's size only. Forward tangents
    /// ([`ForwardTangent`]) are not a candidate: on every spec here they give more
    /// operations than either form. A strategy whose design outgrows the node limit leaves
    /// the choice to the other; ties go to the first, and to the separate divisions, so
    /// the choice is deterministic.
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
        Ok(design.sharing_reciprocals_where_cheaper())
    }

    /// The design with the tracking law's divisions sharing one reciprocal where the cost
    /// model says that is cheaper.
    ///
    /// Not the barrier law's, measured: there the cost model takes the rewrite too, but the
    /// W' identity (`tests/lyapunov.rs`, the sixth-order barrier law and chain7's branch
    /// point), measured in forward mode along the closed loop, drifts past its 1e-9 with it:
    /// each reciprocal taken from the product carries the u-dependence of p1 (b^gamma - u^gamma),
    /// which cancels only in exact arithmetic, and the barrier's terms, large near the bounds,
    /// amplify the rounding of that cancellation. The tracking law's identity holds.
    ///
    /// Nor an f32 law's: `backstep certify` bounds its rounding over a box by running error
    /// analysis in interval form, on the schedule the code is printed from, and the products
    /// of the shared reciprocal with the factors it stands for defeat that (the dependency
    /// problem: measured on the paper's box, 10^7 times the largest bound at a point, after
    /// 20,000 more boxes; 1.2 times with the divisions apart, `tests/float32.rs`). A
    /// single-precision target, a microcontroller, is where that certificate is wanted.
    fn sharing_reciprocals_where_cheaper(self) -> Design {
        let law = LawKind::Tracking;
        if self.model.float() == FloatType::F32 {
            return self;
        }
        match self.with_shared_tracking_reciprocal() {
            Some(mut shared) if law_cost(&shared, law) < law_cost(&self, law) => {
                shared.tracking_apart = Some(self.tracking);
                shared
            }
            _ => self,
        }
    }

    /// The design with the tracking law's divisions sharing one reciprocal, or `None` where
    /// it has other than two to share.
    fn with_shared_tracking_reciprocal(&self) -> Option<Design> {
        let mut design = self.clone();
        let s = &design.tracking;
        let ids = share_reciprocals(&mut design.model.graph, s.u_c, &s.ids())?;
        design.tracking = s.with_ids(&ids);
        Some(design)
    }
}

/// The strategies [`Design::new`] chooses from, in the order ties are broken.
pub const STRATEGIES: [JetForm; 2] = [JetForm::Derivatives, JetForm::Coefficients];

/// The cost of a law's emitted body, by the cost model.
fn law_cost(design: &Design, law: LawKind) -> u64 {
    Function::Law(law).schedule(design).body.total_cost()
}
