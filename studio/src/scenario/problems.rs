//! The one collector of a scenario's problems, and the error they make.

use backstep_design::TomlText;
use toml::Spanned;

/// Why a scenario cannot be run: every message names the file and, where there is one, the
/// key and its line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", .messages.join("\nerror: "))]
pub struct ScenarioError {
    pub messages: Vec<String>,
}

impl ScenarioError {
    pub(crate) fn one(message: String) -> ScenarioError {
        ScenarioError {
            messages: vec![message],
        }
    }
}

/// The one collector of a scenario's problems: each message names the file, the key and,
/// where the key has one, its line, so that one pass reports every mistake.
pub struct Problems<'a> {
    file: String,
    source: Option<TomlText<'a>>,
    messages: Vec<String>,
}

impl<'a> Problems<'a> {
    /// A collector for the file `file`, whose text gives lines to byte offsets when known.
    pub fn new(file: &str, text: Option<&'a str>) -> Problems<'a> {
        Problems {
            file: file.to_owned(),
            source: text.map(TomlText::new),
            messages: Vec::new(),
        }
    }

    /// A problem with `key`, at the byte `offset` of the file's text when known.
    pub fn report(&mut self, key: &str, offset: Option<usize>, message: impl Into<String>) {
        let at = match (offset, &self.source) {
            (Some(offset), Some(source)) => format!(" (line {})", source.line(offset)),
            _ => String::new(),
        };
        self.messages
            .push(format!("{}: `{key}`{at}: {}", self.file, message.into()));
    }

    /// A problem with a value's key, at the value's line.
    pub fn report_at<T>(&mut self, key: &str, value: &Spanned<T>, message: impl Into<String>) {
        self.report(key, Some(value.span().start), message);
    }

    /// How many problems so far.
    pub fn len(&self) -> usize {
        self.messages.len()
    }

    /// Whether there is none so far.
    pub fn is_empty(&self) -> bool {
        self.messages.is_empty()
    }

    /// Every problem as one error, or `Ok` when there is none.
    pub fn finish(self) -> Result<(), ScenarioError> {
        if self.messages.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError {
                messages: self.messages,
            })
        }
    }
}
