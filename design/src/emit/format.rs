//! `backstep expand`'s formatting: prettyplease for the items, each body's text spliced in.
//!
//! Parsing an adaptive sixth-order law's 50,000 statements back from tokens, only to print
//! them again, took most of `backstep expand`. The items around the bodies are few: they
//! are formatted by prettyplease as always, with a placeholder statement per body
//! ([`Form::Text`]). Each placeholder line is then replaced by the body's statements. A
//! statement that prettyplease prints on one line as the printer spells it (no block, and
//! within the margin) is copied; the others, the conditionals and the long ones, go
//! through prettyplease too, formatted at the body's depth, so that they break as they
//! would in place. The output is prettyplease's of the whole file, byte for byte: the test
//! `expand_formats_as_prettyplease_does` holds every spec to it.

use super::bodies::{Bodies, Form};
use super::rust::{bodies, standalone_with};
use crate::design::Design;

/// The longest line, indentation included, that is copied as printed: prettyplease's margin
/// (its `MARGIN`, 0.3). A statement without a block that fits in it is printed on one line,
/// as spelled; one column more and `specs/paper.toml` has a statement prettyplease breaks
/// (`expand_formats_as_prettyplease_does` fails at 90).
const COPIED_WIDTH: usize = 89;

/// The line between two statements formatted together.
const SEPARATOR: &str = "__backstep_split!();";

/// The standalone file of a design, formatted.
pub fn formatted(design: &Design) -> Result<String, syn::Error> {
    let mut bodies = bodies(design, Form::Text);
    let items = standalone_with(design, &mut bodies);
    let skeleton = prettyplease::unparse(&syn::parse2(items)?);
    let mut out = String::with_capacity(skeleton.len() + bodies_len(&skeleton, &bodies));
    for line in skeleton.lines() {
        match body_at(line, &bodies) {
            Some((indent, text)) => splice(&mut out, indent, text)?,
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    Ok(out)
}

/// The body a skeleton line is the placeholder of, with the line's indentation.
fn body_at<'b>(line: &str, bodies: &'b Bodies) -> Option<(usize, &'b str)> {
    let statement = line.trim_start_matches(' ');
    let name = statement.strip_suffix("!();")?;
    Some((line.len() - statement.len(), bodies.text_of(name)?))
}

/// About the size of the bodies' text, to allocate the output once.
fn bodies_len(skeleton: &str, bodies: &Bodies) -> usize {
    skeleton
        .lines()
        .filter_map(|line| body_at(line, bodies))
        .map(|(indent, text)| text.len() + indent * text.lines().count())
        .sum()
}

/// Writes a body's statements at `indent`: each one copied where prettyplease would print
/// it as spelled, the rest formatted by prettyplease, in order.
fn splice(out: &mut String, indent: usize, text: &str) -> Result<(), syn::Error> {
    let copied =
        |statement: &str| indent + statement.len() <= COPIED_WIDTH && !statement.contains('{');
    let others: Vec<&str> = text.lines().filter(|s| !copied(s)).collect();
    let mut formatted = format_at_depth(&others, indent)?.into_iter();
    let pad = " ".repeat(indent);
    for statement in text.lines() {
        if copied(statement) {
            out.push_str(&pad);
            out.push_str(statement);
            out.push('\n');
        } else if let Some(lines) = formatted.next() {
            out.push_str(&lines);
        }
    }
    Ok(())
}

/// Statements formatted by prettyplease as they would be at `indent` (a multiple of four),
/// each as its lines: inside a function nested in modules to that depth, with a separator
/// statement between them.
fn format_at_depth(statements: &[&str], indent: usize) -> Result<Vec<String>, syn::Error> {
    if statements.is_empty() {
        return Ok(Vec::new());
    }
    if indent < 4 || !indent.is_multiple_of(4) {
        return Err(internal("a body outside every item"));
    }
    let depth = indent / 4;
    let mut source = "mod m {\n".repeat(depth - 1);
    source.push_str("fn f() {\n");
    source.push_str(&statements.join(&format!("\n{SEPARATOR}\n")));
    source.push_str("\n}\n");
    source.push_str(&"}\n".repeat(depth - 1));
    let file = syn::parse_file(&source)?;
    let printed = prettyplease::unparse(&file);
    // The lines inside the function: after its `fn f() {`, before its closing brace.
    let lines: Vec<&str> = printed.lines().collect();
    let open = lines.iter().position(|l| l.trim() == "fn f() {");
    let closing = format!("{}}}", " ".repeat(indent - 4));
    let close = lines.iter().rposition(|l| *l == closing);
    let (Some(open), Some(close)) = (open, close) else {
        return Err(internal("a formatted body lost its function"));
    };
    let mut chunks = vec![String::new()];
    for line in &lines[open + 1..close] {
        if line.trim() == SEPARATOR {
            chunks.push(String::new());
        } else if let Some(chunk) = chunks.last_mut() {
            chunk.push_str(line);
            chunk.push('\n');
        }
    }
    if chunks.len() == statements.len() {
        Ok(chunks)
    } else {
        Err(internal(
            "a formatted body has a different number of statements",
        ))
    }
}

/// An error of this module's own, never of the spec's.
fn internal(message: &str) -> syn::Error {
    syn::Error::new(
        proc_macro2::Span::call_site(),
        format!("internal error formatting the code: {message}; please report it"),
    )
}
