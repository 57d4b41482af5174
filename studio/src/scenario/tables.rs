//! The one reader of a scenario's optional tables (`[explore]`, `[certify]`, ...): the
//! table alone, deserialized from the file's text so that every value keeps its place in it.

use super::{Scenario, ScenarioError};
use backstep_design::TomlText;
use serde::Deserialize;
use serde::de::{DeserializeSeed, Deserializer, IgnoredAny, MapAccess, Visitor};
use std::marker::PhantomData;
use std::path::Path;
use toml::Spanned;

impl Scenario {
    /// The table `name` of the scenario file with the byte offset of its header; its
    /// absence is refused with `missing`, the message that says what to add, and a table
    /// that does not read with its line, `what` naming it (`"[explore] table"`).
    pub(crate) fn table<T: for<'de> Deserialize<'de>>(
        &self,
        name: &'static str,
        what: &str,
        missing: &str,
    ) -> Result<(T, usize), ScenarioError> {
        table(&self.path, &self.text, name, what, missing)
    }
}

/// The table `name` of a scenario file's `text` (read from `path`), with the byte offset
/// of its header, or `None` where the file has none: of either kind of scenario.
pub(crate) fn optional_table<T: for<'de> Deserialize<'de>>(
    path: &Path,
    text: &str,
    name: &'static str,
    what: &str,
) -> Result<Option<(T, usize)>, ScenarioError> {
    let file = path.display().to_string();
    let source = TomlText::new(text);
    let refuse =
        |error: toml::de::Error| ScenarioError::one(source.parse_error(&file, what, &error));
    let document = toml::Deserializer::parse(text).map_err(refuse)?;
    let table = Pick::<T> {
        name,
        table: PhantomData,
    }
    .deserialize(document)
    .map_err(refuse)?;
    Ok(table.map(|t| {
        let at = t.span().start;
        (t.into_inner(), at)
    }))
}

/// [`optional_table`], where the table is required: its absence is refused with `missing`.
pub(crate) fn table<T: for<'de> Deserialize<'de>>(
    path: &Path,
    text: &str,
    name: &'static str,
    what: &str,
    missing: &str,
) -> Result<(T, usize), ScenarioError> {
    optional_table(path, text, name, what)?
        .ok_or_else(|| ScenarioError::one(format!("{}: {missing}", path.display())))
}

/// Deserializes the one entry `name` of a document, skipping the others.
struct Pick<T> {
    name: &'static str,
    table: PhantomData<T>,
}

impl<'de, T: Deserialize<'de>> DeserializeSeed<'de> for Pick<T> {
    type Value = Option<Spanned<T>>;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_map(self)
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for Pick<T> {
    type Value = Option<Spanned<T>>;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a scenario file")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut found = None;
        while let Some(key) = map.next_key::<String>()? {
            if key == self.name {
                found = Some(map.next_value::<Spanned<T>>()?);
            } else {
                map.next_value::<IgnoredAny>()?;
            }
        }
        Ok(found)
    }
}
