//! The node types of the DAG: ids, leaves, functions, constants and the nodes themselves,
//! with their allocation-free traversal. The invariants the graph keeps are on `dag/mod.rs`.

/// A handle on a node of a [`Graph`](super::Graph). Ids are dense and ordered by creation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Id(pub(super) u32);

impl Id {
    /// The index of the node in the graph's node vector.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The id of the node at `index`; only meaningful for an index below the graph's length.
    pub(crate) fn from_index(index: usize) -> Id {
        Id(index as u32)
    }
}

/// A leaf of the DAG: a value supplied at evaluation time.
///
/// The derive order is the canonical order of leaves in emitted code and in the chain rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Var {
    /// State x_{i+1} (0-based index).
    State(usize),
    /// The actuator state u_{j+1} of input j (0-based), which drives the last level's
    /// channel j; a single-input plant's u is `Input(0)`.
    Input(usize),
    /// A plant parameter, by index into the model's parameter list.
    Param(usize),
    /// `Ref(j, k)`: the k-th time derivative of output j's reference y_d,j (0-based; a
    /// single-output plant's jet is `Ref(0, k)`).
    Ref(usize, usize),
    /// `Lower(j, k)`: the k-th time derivative of output j's lower bound y_lo,j.
    Lower(usize, usize),
    /// `Upper(j, k)`: the k-th time derivative of output j's upper bound y_hi,j.
    Upper(usize, usize),
    /// Gain k_{i+1} (0-based index); gains k_1..k_{n+1}.
    Gain(usize),
    /// `Actuator(constant, j)`: an actuator constant of input j's actuator (0-based; a
    /// single-input plant's are `Actuator(constant, 0)`).
    Actuator(ActuatorConst, usize),
    /// `Delta(j)`: output j's barrier delta > 0 (a single-input plant's is `Delta(0)`).
    Delta(usize),
    /// The estimate theta_hat_{k+1} of the adaptive laws' k-th unknown parameter (0-based,
    /// in the order of the spec's `unknown`).
    Estimate(usize),
    /// The adaptation gain gamma_{k+1}, Gamma's k-th diagonal entry.
    Adaptation(usize),
}

/// The actuator constants that are runtime values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ActuatorConst {
    P1,
    P2,
    UMin,
    UMax,
}

impl ActuatorConst {
    /// Every constant, in the order a function loads them.
    pub const ALL: [ActuatorConst; 4] = [
        ActuatorConst::P1,
        ActuatorConst::P2,
        ActuatorConst::UMin,
        ActuatorConst::UMax,
    ];

    /// Its place in [`ActuatorConst::ALL`]: the one order of the constants, which a law's
    /// loads, the evaluator's input array and the C's parameters all follow.
    pub fn position(self) -> usize {
        match self {
            ActuatorConst::P1 => 0,
            ActuatorConst::P2 => 1,
            ActuatorConst::UMin => 2,
            ActuatorConst::UMax => 3,
        }
    }

    /// The name of the runtime's `ActuatorParams` field that holds it, which is also the
    /// local a function loads it into.
    pub fn field(self) -> &'static str {
        match self {
            ActuatorConst::P1 => "p1",
            ActuatorConst::P2 => "p2",
            ActuatorConst::UMin => "u_min",
            ActuatorConst::UMax => "u_max",
        }
    }
}

/// The smooth elementary functions a spec may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Func {
    Sqrt,
    Exp,
    Ln,
    Sin,
    Cos,
    Tan,
    Tanh,
}

impl Func {
    /// Every function, in the order of the enum.
    pub const ALL: [Func; 7] = [
        Func::Sqrt,
        Func::Exp,
        Func::Ln,
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Tanh,
    ];

    /// The method name in Rust source, which is also the runtime math function's name.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Tanh => "tanh",
        }
    }

    /// Looks a method name up; `None` for anything that is not a supported smooth function.
    pub fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "sqrt" => Func::Sqrt,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "tanh" => Func::Tanh,
            _ => return None,
        })
    }

    /// Evaluates the function on a float, for constant folding and the interpreter.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sqrt => x.sqrt(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Tanh => x.tanh(),
        }
    }
}

/// A constant, stored by its bits so that nodes can be hashed and compared exactly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Konst(u64);

impl Konst {
    pub fn new(value: f64) -> Konst {
        // -0.0 and 0.0 are the same constant for the design; one node serves both.
        let value = if value == 0.0 { 0.0 } else { value };
        Konst(value.to_bits())
    }

    pub fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

/// One node of the DAG. See the module docs for the invariants the constructors keep.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    Const(Konst),
    Var(Var),
    Add(Box<[Id]>),
    Mul(Box<[Id]>),
    /// A constant multiple `c * x`.
    Scale(Konst, Id),
    Powi(Id, i32),
    /// `base.powf(exponent)` with a constant, non-integer exponent.
    Powf(Id, Konst),
    Call(Func, Id),
    /// The value of a `Scale` node, used whole: a product keeps it as one factor instead of
    /// pulling its constant out. Taylor coefficients (x^(k) / k!) are such values; held,
    /// each is multiplied out once where it is formed, not once in every product using it.
    Held(Id),
    /// `if cond > 0 { positive } else { otherwise }`: the piecewise node.
    /// Its derivative is the derivative of the active branch.
    Select {
        cond: Id,
        positive: Id,
        otherwise: Id,
    },
}

impl Node {
    /// The same node with each child replaced by `f(child)`: the one traversal that
    /// rebuilding passes (substitution) need, named as egg names it (its `for_each` visits).
    pub fn map_children(&self, mut f: impl FnMut(Id) -> Id) -> Node {
        match self {
            Node::Const(_) | Node::Var(_) => self.clone(),
            Node::Add(ops) => Node::Add(ops.iter().map(|&op| f(op)).collect()),
            Node::Mul(ops) => Node::Mul(ops.iter().map(|&op| f(op)).collect()),
            Node::Scale(c, x) => Node::Scale(*c, f(*x)),
            Node::Powi(base, k) => Node::Powi(f(*base), *k),
            Node::Powf(base, p) => Node::Powf(f(*base), *p),
            Node::Call(func, arg) => Node::Call(*func, f(*arg)),
            Node::Held(x) => Node::Held(f(*x)),
            Node::Select {
                cond,
                positive,
                otherwise,
            } => Node::Select {
                cond: f(*cond),
                positive: f(*positive),
                otherwise: f(*otherwise),
            },
        }
    }

    /// Calls `f` on each child, in operand order, without allocating: the visit every
    /// analysis (reachability, use counts, depths) needs.
    pub fn for_each_child(&self, mut f: impl FnMut(Id)) {
        match self {
            Node::Const(_) | Node::Var(_) => {}
            Node::Add(ops) | Node::Mul(ops) => ops.iter().copied().for_each(f),
            Node::Powi(base, _)
            | Node::Powf(base, _)
            | Node::Call(_, base)
            | Node::Held(base)
            | Node::Scale(_, base) => f(*base),
            Node::Select {
                cond,
                positive,
                otherwise,
            } => {
                f(*cond);
                f(*positive);
                f(*otherwise);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::ActuatorConst;

    #[test]
    fn each_actuator_constant_sits_at_its_place_in_all() {
        for (i, constant) in ActuatorConst::ALL.into_iter().enumerate() {
            assert_eq!(constant.position(), i, "{constant:?}");
        }
    }
}
