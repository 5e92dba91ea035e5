//! Phones to viseme classes, from the table `lexicon/visemes.tsv`.

use super::Phone;

/// The shipped table.
pub const BUILTIN_TABLE: &str = include_str!("../../lexicon/visemes.tsv");

/// Viseme classes and the class of every phone.
#[derive(Clone, Debug, PartialEq)]
pub struct VisemeTable {
    /// Class names, in order of first appearance in the table.
    pub classes: Vec<String>,
    of_phone: Vec<usize>,
}

/// A table that is not one class per phone.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}:{line}: {message}")]
pub struct VisemeError {
    /// The table's name (its path).
    pub source_name: String,
    /// The line, counted from 1.
    pub line: usize,
    /// What is wrong, in words.
    pub message: String,
}

impl VisemeTable {
    /// The shipped table.
    pub fn builtin() -> VisemeTable {
        VisemeTable::parse(BUILTIN_TABLE, "lexicon/visemes.tsv")
            .expect("shipped viseme table is complete")
    }

    /// Parses `PHONE<TAB>CLASS` lines (`#` comments); every phone must appear exactly once.
    pub fn parse(text: &str, source: &str) -> Result<VisemeTable, VisemeError> {
        let err = |line, message: String| VisemeError {
            source_name: source.into(),
            line,
            message,
        };
        let mut classes: Vec<String> = Vec::new();
        let mut of_phone = vec![usize::MAX; Phone::ALL.len()];
        for (i, l) in text.lines().enumerate() {
            let l = l.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let mut f = l.split_whitespace();
            let (Some(p), Some(c), None) = (f.next(), f.next(), f.next()) else {
                return Err(err(i + 1, format!("expected `PHONE CLASS`, found {l:?}")));
            };
            let phone =
                Phone::parse(p).ok_or_else(|| err(i + 1, format!("unknown phone {p:?}")))?;
            if of_phone[phone.index()] != usize::MAX {
                return Err(err(i + 1, format!("phone {phone} listed twice")));
            }
            let k = classes.iter().position(|x| x == c).unwrap_or_else(|| {
                classes.push(c.to_string());
                classes.len() - 1
            });
            of_phone[phone.index()] = k;
        }
        if let Some(k) = of_phone.iter().position(|&k| k == usize::MAX) {
            return Err(err(
                0,
                format!("phone {} has no viseme class", Phone::ALL[k]),
            ));
        }
        Ok(VisemeTable { classes, of_phone })
    }

    /// Index of `p`'s class in `classes`.
    pub fn class_index(&self, p: Phone) -> usize {
        self.of_phone[p.index()]
    }

    /// Name of `p`'s class.
    pub fn class_of(&self, p: Phone) -> &str {
        &self.classes[self.class_index(p)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_table_gives_every_phone_a_class() {
        let t = VisemeTable::builtin();
        assert_eq!(t.class_of(Phone::P), t.class_of(Phone::M));
        assert_ne!(t.class_of(Phone::P), t.class_of(Phone::F));
        assert_eq!(t.class_of(Phone::Sil), "silence");
    }

    #[test]
    fn a_missing_phone_is_an_error() {
        assert!(VisemeTable::parse("p\tbilabial\n", "x").is_err());
    }
}
