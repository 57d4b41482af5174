//! The documented limits on everything a spec controls, and the token pre-scan that enforces
//! the syntactic ones before any recursive parser sees the tokens.
//!
//! Architecture invariant: *errors, never panics*. syn's parser, its `Drop`, the lowering, the
//! DAG's calculus and the emitter all recurse on the expression tree. Two things together make
//! that safe for any input. First, every input is measured here, iteratively, before syn parses
//! it: a right-hand side longer or deeper than the limits below is a spanned error naming the
//! state and the limit. Second, the work runs on a stack sized for those limits
//! ([`with_design_stack`]), so the recursion that remains has a known bound and a known stack.
//! The design itself is bounded by [`MAX_GRAPH_NODES`], checked as it grows.

use proc_macro2::{Span, TokenStream, TokenTree};

/// The largest plant order n. The design's size grows polynomially with n; past this order
/// it would not fit in the node budget for any realistic plant.
pub const MAX_ORDER: usize = 32;

/// The most tokens one right-hand side may have (a flat sum of about 5,000 terms).
pub const MAX_RHS_TOKENS: usize = 10_000;

/// The deepest nesting of parentheses (or brackets) in one right-hand side.
pub const MAX_NESTING: usize = 128;

/// The longest method chain (`x1.sin().cos()…`) and the longest run of unary minus signs.
pub const MAX_CHAIN: usize = 128;

/// The most characters of one numeric literal; longer ones cost the parser quadratic time
/// and carry no more precision than an f64 holds.
pub const MAX_LITERAL_CHARS: usize = 64;

/// The most characters of one right-hand side in a spec file, checked before it is tokenized.
pub const MAX_RHS_CHARS: usize = 200_000;

/// The largest |k| of a `powi(k)` literal.
pub const MAX_POWI_EXPONENT: i32 = 1024;

/// The largest |k| the DAG folds powers into (`x.powi(a).powi(b)` is `x^(ab)`): beyond it
/// the powers stay separate nodes. Derivatives lower an exponent by one per order, at most
/// `MAX_ORDER + 2` times, so every exponent stays far inside i32 and `k - 1`, `-k` and sums
/// of exponents can never overflow.
pub const MAX_FOLDED_EXPONENT: i32 = 1 << 24;

/// The largest barrier exponent r (the constrained law uses phi_1^(2r)).
pub const MAX_BARRIER_ORDER: u32 = 32;

/// The most unknown parameters a spec may list (`unknown`): the adaptive laws carry one
/// estimate per unknown as controller state, and each estimate adds a partial derivative of
/// every virtual control, so the design grows with their number.
pub const MAX_UNKNOWNS: usize = 8;

/// The most inputs a plant may have (m, the width of each level): each level's G_i is
/// m x m, and the design solves with it by elimination whose pivots are chosen at run time,
/// so its operations grow as m^3 per solve (docs/performance.md measures them), and the
/// determinant that proves a G_i not identically singular as m 2^m.
pub const MAX_INPUTS: usize = 6;

/// The highest order a spec evaluated at run time may have (`backstep simulate`): the
/// orders `backstep_eval::with_order!` dispatches, each an instantiation of the
/// runtime's controllers and simulations, so this also bounds the command's code size.
pub const MAX_DYNAMIC_ORDER: usize = 16;

/// The accepted range of gamma, the exponent of the actuator's h(u). Below 0.5, h is close
/// to 0 over most of (u_min, u_max) and the command u_c / h overflows; above 64, h is a step.
pub const GAMMA_RANGE: (f64, f64) = (0.5, 64.0);

/// The most expression nodes a design may build (both laws, every derivative). About 250
/// bytes each with the memo tables, so the design stays well under 1 GiB; the design stops
/// with an error that says how far it got and how big it would have grown.
pub const MAX_GRAPH_NODES: usize = 2_000_000;

/// The stack the design runs on. With the limits above, the deepest recursion (syn's parser
/// at [`MAX_NESTING`], the calculus on a flat sum of [`MAX_RHS_TOKENS`]) needs a few tens of
/// MiB; this leaves a wide margin. The memory is reserved, and touched only as used.
pub const DESIGN_STACK_BYTES: usize = 512 << 20;

/// The stack a caller must have left for the design to run where it is.
const DESIGN_STACK_NEEDED: usize = DESIGN_STACK_BYTES / 2;

/// Runs `work` with at least half of [`DESIGN_STACK_BYTES`] of stack: where it is, when that
/// much is left (inside another `with_design_stack`, or on the CLI's worker thread), else on
/// a new stack of [`DESIGN_STACK_BYTES`], on the current thread, so that spans and the
/// proc-macro bridge stay valid (a new thread would lose both). Nested calls reuse one stack.
pub fn with_design_stack<R>(work: impl FnOnce() -> R) -> R {
    stacker::maybe_grow(DESIGN_STACK_NEEDED, DESIGN_STACK_BYTES, work)
}

/// What is wrong with a right-hand side's tokens, if anything.
#[derive(Clone, Debug)]
pub struct TokenLimit {
    pub span: Span,
    pub message: String,
}

/// Measures a right-hand side's tokens against the limits, without recursion: its token
/// count, its nesting depth, its method chains and runs of operators, and its literals.
pub fn scan_tokens(tokens: TokenStream) -> Result<(), TokenLimit> {
    let too_long = |span: Span, message: String| Err(TokenLimit { span, message });
    let mut count = 0usize;
    // An explicit stack of the groups being walked, so depth costs heap, not stack. Each
    // level counts its own method chain (`.name(…)` repeated) and its run of operators
    // (`- - - x`), since syn recurses on both.
    let mut stack: Vec<Level> = vec![Level::new(tokens)];
    while let Some(level) = stack.last_mut() {
        let Some(tree) = level.tokens.next() else {
            stack.pop();
            continue;
        };
        count += 1;
        if count > MAX_RHS_TOKENS {
            return too_long(
                tree.span(),
                format!(
                    "the right-hand side has more than {MAX_RHS_TOKENS} tokens, the limit; split it with intermediate parameters or simplify it"
                ),
            );
        }
        match &tree {
            TokenTree::Punct(punct) if punct.as_char() == '.' => {
                level.dots += 1;
                level.operators = 0;
                if level.dots > MAX_CHAIN {
                    return too_long(
                        punct.span(),
                        format!(
                            "the right-hand side chains more than {MAX_CHAIN} method calls, the limit"
                        ),
                    );
                }
            }
            TokenTree::Punct(punct) => {
                level.dots = 0;
                level.operators += 1;
                if level.operators > MAX_CHAIN {
                    return too_long(
                        punct.span(),
                        format!(
                            "the right-hand side has more than {MAX_CHAIN} operators in a row, the limit"
                        ),
                    );
                }
            }
            TokenTree::Literal(literal) => {
                level.operators = 0;
                let text = literal.to_string();
                if text.len() > MAX_LITERAL_CHARS {
                    return too_long(
                        literal.span(),
                        format!(
                            "a literal of {} characters is longer than {MAX_LITERAL_CHARS}, the limit; an f64 holds 17 significant digits",
                            text.len()
                        ),
                    );
                }
            }
            TokenTree::Ident(_) => level.operators = 0,
            TokenTree::Group(group) => {
                level.operators = 0;
                if stack.len() > MAX_NESTING {
                    return too_long(
                        group.span(),
                        format!(
                            "the right-hand side nests parentheses more than {MAX_NESTING} deep, the limit; remove redundant parentheses"
                        ),
                    );
                }
                stack.push(Level::new(group.stream()));
            }
        }
    }
    Ok(())
}

/// One group being scanned, with the chain and operator run seen so far at its level.
struct Level {
    tokens: proc_macro2::token_stream::IntoIter,
    dots: usize,
    operators: usize,
}

impl Level {
    fn new(tokens: TokenStream) -> Level {
        Level {
            tokens: tokens.into_iter(),
            dots: 0,
            operators: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(text: &str) -> Result<(), String> {
        scan_tokens(text.parse().expect("lexes")).map_err(|limit| limit.message)
    }

    #[test]
    fn ordinary_right_hand_sides_pass() {
        assert_eq!(scan("a * x1.powi(2) + x2"), Ok(()));
        assert_eq!(scan("-(x1.sin().cos()) - -x2"), Ok(()));
        assert_eq!(
            scan(&format!("{}x1{}", "(".repeat(100), ")".repeat(100))),
            Ok(())
        );
    }

    #[test]
    fn each_limit_is_enforced() {
        let deep = format!(
            "{}x1{}",
            "(".repeat(MAX_NESTING + 1),
            ")".repeat(MAX_NESTING + 1)
        );
        assert!(scan(&deep).unwrap_err().contains("nests"));
        let chain = format!("x1{}", ".sin()".repeat(MAX_CHAIN + 1));
        assert!(scan(&chain).unwrap_err().contains("chains"));
        let sum = vec!["x1"; MAX_RHS_TOKENS].join(" + ");
        assert!(scan(&sum).unwrap_err().contains("tokens"));
        let minus = format!("{}x1", "- ".repeat(MAX_CHAIN + 1));
        assert!(scan(&minus).unwrap_err().contains("operators"));
        let literal = format!("1.{}", "0".repeat(MAX_LITERAL_CHARS));
        assert!(scan(&literal).unwrap_err().contains("literal"));
    }

    #[test]
    fn a_chain_of_calls_with_arguments_counts_each_call_once() {
        // `.powi(2)` has a literal argument inside its group, which must not reset the chain.
        let chain = format!("x1{}", ".powi(2)".repeat(MAX_CHAIN + 1));
        assert!(scan(&chain).unwrap_err().contains("chains"));
        let short = format!("x1{}", ".powi(2)".repeat(MAX_CHAIN));
        assert_eq!(scan(&short), Ok(()));
    }
}
