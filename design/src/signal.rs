//! The one table of a law's signals: which there are, in which order, and the name each has
//! in generated code, in `--stats` and in the runtime's signal structs.
//!
//! Design, emission, statistics, the interpreter, the Lyapunov oracle and the `eval` contract
//! all iterate [`Signal::of`] and ask [`Design::signal`](crate::Design::signal) for a
//! signal's node, so no list of signals is spelled out anywhere else: adding a signal is a
//! variant here, its row in the three tables below, and the node the design gives it.

/// Which law a signal belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LawKind {
    /// Problem 1: tracking, with V.
    Tracking,
    /// Problem 2: the barrier-Lyapunov design with output bounds, with W.
    Constrained,
}

impl LawKind {
    /// Both laws, tracking first: the order every listing of them takes.
    pub const ALL: [LawKind; 2] = [LawKind::Tracking, LawKind::Constrained];

    /// The law's name everywhere it is written: `tracking` or `constrained` (`--mode`,
    /// `summary.json`, `certificate.json`, the C functions, the Python API).
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Tracking => "tracking",
            LawKind::Constrained => "constrained",
        }
    }

    /// The law a name means: its [`LawKind::name`], or `barrier` for the constrained law
    /// (the barrier-Lyapunov design), the one rule every front door reads names by.
    pub fn from_name(name: &str) -> Option<LawKind> {
        match name {
            "tracking" => Some(LawKind::Tracking),
            "constrained" | "barrier" => Some(LawKind::Constrained),
            _ => None,
        }
    }
}

impl std::fmt::Display for LawKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One signal of a law. Vector signals are indexed from 0 (`Phi(0)` is phi_1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Signal {
    /// The backstepping error phi_{i+1}.
    Phi(usize),
    /// The virtual control eta_{i+1}.
    Eta(usize),
    /// Its total time derivative.
    EtaDot(usize),
    /// rho_{j+1} = u_{j+1} - eta_n (channel j): one per input, `Rho(0)` for a single input.
    Rho(usize),
    /// Input j's smooth saturation h(u_{j+1}).
    H(usize),
    /// Input j's command u_c.
    Uc(usize),
    /// V (tracking) or W (constrained).
    Lyapunov,
    /// The V' (or W') the design predicts.
    LyapunovRate,
    /// zeta, phi_1 relative to the bound on its side (constrained only).
    Zeta,
    /// alpha = y_d - y_lo (constrained only).
    Alpha,
    /// beta = y_hi - y_d (constrained only).
    Beta,
    /// kbar = sqrt((alpha'/alpha)^2 + (beta'/beta)^2 + delta) (constrained only).
    Kbar,
    /// y_hi - y (constrained only).
    MarginUpper,
    /// y - y_lo (constrained only).
    MarginLower,
    /// The update law's theta_hat'_{k+1} (the adaptive laws only).
    ThetaHatDot(usize),
}

impl Signal {
    /// Every signal of a law of order `n`, in the order the generated code binds them, the
    /// runtime's structs hold them and `--stats` reports them.
    pub fn of(law: LawKind, n: usize) -> Vec<Signal> {
        let mut signals: Vec<Signal> = (0..n).map(Signal::Phi).collect();
        signals.extend((0..n).map(Signal::Eta));
        signals.extend((0..n).map(Signal::EtaDot));
        signals.extend([
            Signal::Rho(0),
            Signal::H(0),
            Signal::Uc(0),
            Signal::Lyapunov,
            Signal::LyapunovRate,
        ]);
        if law == LawKind::Constrained {
            signals.extend([
                Signal::Zeta,
                Signal::Alpha,
                Signal::Beta,
                Signal::Kbar,
                Signal::MarginUpper,
                Signal::MarginLower,
            ]);
        }
        signals
    }

    /// Every signal of a law of a plant of `shape`: [`Signal::of`] for one input; for m
    /// inputs, phi, eta and eta' of every state (flat, level by level), then rho, h and u_c
    /// of every input, V and V'. The barrier's own signals (zeta, alpha, …) are per output
    /// there, and a block law's table does not list them yet.
    pub fn of_shape(law: LawKind, shape: crate::Shape) -> Vec<Signal> {
        if shape.inputs() == 1 {
            return Signal::of(law, shape.order());
        }
        let (states, m) = (shape.states(), shape.inputs());
        let mut signals: Vec<Signal> = (0..states).map(Signal::Phi).collect();
        signals.extend((0..states).map(Signal::Eta));
        signals.extend((0..states).map(Signal::EtaDot));
        signals.extend((0..m).map(Signal::Rho));
        signals.extend((0..m).map(Signal::H));
        signals.extend((0..m).map(Signal::Uc));
        signals.extend([Signal::Lyapunov, Signal::LyapunovRate]);
        signals
    }

    /// Every signal of an adaptive law of order `n` with `p` unknowns: the law's signals,
    /// then theta_hat'.
    pub fn of_adaptive(law: LawKind, n: usize, p: usize) -> Vec<Signal> {
        let mut signals = Signal::of(law, n);
        signals.extend((0..p).map(Signal::ThetaHatDot));
        signals
    }

    /// The field of the runtime's signal struct that holds it; the entries of a vector
    /// signal share one field.
    pub fn field(self, law: LawKind) -> &'static str {
        match (self, law) {
            (Signal::Phi(_), _) => "phi",
            (Signal::Eta(_), _) => "eta",
            (Signal::EtaDot(_), _) => "eta_dot",
            (Signal::Rho(_), _) => "rho",
            (Signal::H(_), _) => "h",
            (Signal::Uc(_), _) => "u_c",
            (Signal::Lyapunov, LawKind::Tracking) => "v",
            (Signal::Lyapunov, LawKind::Constrained) => "w",
            (Signal::LyapunovRate, LawKind::Tracking) => "v_dot",
            (Signal::LyapunovRate, LawKind::Constrained) => "w_dot",
            (Signal::Zeta, _) => "zeta",
            (Signal::Alpha, _) => "alpha",
            (Signal::Beta, _) => "beta",
            (Signal::Kbar, _) => "kbar",
            (Signal::MarginUpper, _) => "margin_upper",
            (Signal::MarginLower, _) => "margin_lower",
            (Signal::ThetaHatDot(_), _) => "theta_hat_dot",
        }
    }

    /// The name of its local in generated code, and of its row in `--stats`: the field,
    /// with a vector entry's 1-based index (`phi_1`).
    ///
    /// A per-input signal of input 0 keeps the single-input name (`rho`, `h`, `u_c`), so a
    /// single-input law's names are today's; another input's takes its 1-based index
    /// (`u_c_2`). [`Signal::local_in`] names a block plant's input 0 too.
    pub fn local(self, law: LawKind) -> String {
        match self {
            Signal::Phi(i) | Signal::Eta(i) | Signal::EtaDot(i) | Signal::ThetaHatDot(i) => {
                format!("{}_{}", self.field(law), i + 1)
            }
            Signal::Rho(j) | Signal::H(j) | Signal::Uc(j) if j > 0 => {
                format!("{}_{}", self.field(law), j + 1)
            }
            other => other.field(law).to_owned(),
        }
    }

    /// [`Signal::local`] in a plant of `inputs` inputs: with several, every per-input
    /// signal takes its 1-based index (`u_c_1`, `u_c_2`).
    pub fn local_in(self, law: LawKind, inputs: usize) -> String {
        match self {
            Signal::Rho(j) | Signal::H(j) | Signal::Uc(j) if inputs > 1 => {
                format!("{}_{}", self.field(law), j + 1)
            }
            other => other.local(law),
        }
    }

    /// Whether it is one of the backstepping signals every law has, which the runtime
    /// holds in the `Backstepping` struct its signal structs embed.
    pub fn is_backstepping(self) -> bool {
        matches!(
            self,
            Signal::Phi(_)
                | Signal::Eta(_)
                | Signal::EtaDot(_)
                | Signal::Rho(_)
                | Signal::H(_)
                | Signal::Uc(_)
        )
    }

    /// Whether the runtime's struct holds it in a vector field.
    pub fn is_vector_entry(self) -> bool {
        matches!(
            self,
            Signal::Phi(_) | Signal::Eta(_) | Signal::EtaDot(_) | Signal::ThetaHatDot(_)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_names_every_signal_once() {
        for law in [LawKind::Tracking, LawKind::Constrained] {
            let signals = Signal::of(law, 3);
            let mut locals: Vec<String> = signals.iter().map(|s| s.local(law)).collect();
            let count = locals.len();
            locals.sort();
            locals.dedup();
            assert_eq!(locals.len(), count, "{law:?}: a local name repeats");
            assert_eq!(
                count,
                9 + 5 + if law == LawKind::Constrained { 6 } else { 0 }
            );
        }
        assert_eq!(Signal::EtaDot(1).local(LawKind::Tracking), "eta_dot_2");
        assert_eq!(Signal::Lyapunov.local(LawKind::Constrained), "w");
        assert_eq!(Signal::Uc(0).field(LawKind::Tracking), "u_c");
        assert_eq!(
            Signal::Uc(0).local(LawKind::Tracking),
            "u_c",
            "one input's name"
        );
    }
}
