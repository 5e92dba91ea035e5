//! From the labels users bring (ARPAbet with stress, MFA's empty intervals, IPA or SAMPA
//! through a mapping table) to the project's phone set, and the options every label reader
//! takes.

use super::error::LabelError;
use crate::phonetics::Phone;
use std::collections::HashMap;
use std::path::Path;

/// How to read labels: which TextGrid tier, and an optional symbol mapping.
#[derive(Clone, Debug)]
pub struct LabelOptions {
    /// TextGrid tier name (default: a tier called phones/phone/phons/phonemes/segments, else
    /// the first interval tier).
    pub tier: Option<String>,
    /// Symbol table for labels that are not ARPAbet (IPA, SAMPA, or corpus oddities); `None`
    /// reads plain ARPAbet with the silence labels.
    pub mapping: Option<PhoneMapping>,
}

impl Default for LabelOptions {
    /// A tier named like `phones` (else the first interval tier), and ARPAbet with the merged
    /// clusters of `lexicon/mappings/arpabet-extra.map` (such as praatio's `PT`): how every
    /// reader of label files — the commands' `--align`/`--labels`, and a corpus's alignments —
    /// reads them unless told otherwise.
    fn default() -> Self {
        LabelOptions {
            tier: None,
            mapping: Some(PhoneMapping::arpabet_extra()),
        }
    }
}

/// A table from label symbols to one or more phones (a multi-phone entry splits its interval
/// evenly), loaded from a file of `SYMBOL PHONE [PHONE…]` lines, `#` comments (a `#` that
/// starts a word). The line
/// `@fallback arpabet` lets symbols absent from the table be read as ARPAbet.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneMapping {
    /// Name of the table in error messages (its path).
    pub name: String,
    /// Symbol ↦ phones.
    pub table: HashMap<String, Vec<Phone>>,
    /// Whether symbols absent from the table are read as ARPAbet.
    pub fallback_arpabet: bool,
}

/// The IPA table shipped in `lexicon/mappings/ipa.map`.
pub const IPA_MAP: &str = include_str!("../../../lexicon/mappings/ipa.map");
/// The SAMPA/X-SAMPA table shipped in `lexicon/mappings/sampa.map`.
pub const SAMPA_MAP: &str = include_str!("../../../lexicon/mappings/sampa.map");
/// ARPAbet plus merged clusters such as praatio's `PT` (`lexicon/mappings/arpabet-extra.map`).
pub const ARPABET_EXTRA_MAP: &str = include_str!("../../../lexicon/mappings/arpabet-extra.map");

impl PhoneMapping {
    /// Parses mapping text; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<PhoneMapping, LabelError> {
        let mut m = PhoneMapping {
            name: name.to_string(),
            table: HashMap::new(),
            fallback_arpabet: false,
        };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = match raw.find('#') {
                Some(0) => "",
                Some(k) if raw[..k].ends_with(char::is_whitespace) => &raw[..k],
                _ => raw,
            }
            .trim();
            if line.is_empty() {
                continue;
            }
            if line.split_whitespace().next() == Some("@fallback") {
                if line.split_whitespace().collect::<Vec<_>>() == ["@fallback", "arpabet"] {
                    m.fallback_arpabet = true;
                    continue;
                }
                return Err(LabelError::Syntax {
                    path: name.into(),
                    line: i + 1,
                    message: format!("unknown directive {line:?} (expected `@fallback arpabet`)"),
                });
            }
            let mut parts = line.split_whitespace();
            let sym = parts.next().unwrap_or_default().to_string();
            let mut phones = Vec::new();
            for p in parts {
                phones.push(Phone::parse(p).ok_or_else(|| LabelError::Syntax {
                    path: name.into(),
                    line: i + 1,
                    message: format!(
                        "{p:?} is not a phone of the phone set (in the entry for {sym:?})"
                    ),
                })?);
            }
            if phones.is_empty() {
                return Err(LabelError::Syntax {
                    path: name.into(),
                    line: i + 1,
                    message: format!("expected `SYMBOL PHONE [PHONE…]`, found {raw:?}"),
                });
            }
            m.table.insert(sym, phones);
        }
        Ok(m)
    }

    /// Reads a mapping file.
    pub fn load(path: &Path) -> Result<PhoneMapping, LabelError> {
        let text = std::fs::read_to_string(path).map_err(|source| LabelError::Io {
            path: path.display().to_string(),
            source,
        })?;
        PhoneMapping::parse(&text, &path.display().to_string())
    }

    /// The shipped IPA table.
    pub fn ipa() -> PhoneMapping {
        PhoneMapping::parse(IPA_MAP, "lexicon/mappings/ipa.map").expect("shipped table parses")
    }

    /// The shipped SAMPA table.
    pub fn sampa() -> PhoneMapping {
        PhoneMapping::parse(SAMPA_MAP, "lexicon/mappings/sampa.map").expect("shipped table parses")
    }

    /// ARPAbet with the extra clusters of `lexicon/mappings/arpabet-extra.map`.
    pub fn arpabet_extra() -> PhoneMapping {
        PhoneMapping::parse(ARPABET_EXTRA_MAP, "lexicon/mappings/arpabet-extra.map")
            .expect("shipped table parses")
    }

    fn lookup(&self, label: &str) -> Option<&Vec<Phone>> {
        if let Some(p) = self.table.get(label) {
            return Some(p);
        }
        // Stress and length marks do not change the phone.
        let bare: String = label
            .chars()
            .filter(|c| {
                !matches!(
                    c,
                    'ˈ' | 'ˌ' | 'ː' | 'ˑ' | ':' | '"' | '%' | 'ʰ' | 'ʷ' | 'ʲ' | '\u{0300}'
                        ..='\u{036f}'
                )
            })
            .collect();
        self.table.get(&bare)
    }
}

/// Non-speech labels of the formats users bring: MFA's `spn` (spoken noise) and `<unk>`,
/// Kaldi's `nsn`, and noises and laughter. Read as `sp` — a pause inside speech, the mouth at
/// rest — unless a mapping table says otherwise (the command line's `--non-speech silence`
/// maps them to `sil`).
pub const NON_SPEECH_LABELS: &[&str] = &[
    "spn",
    "<unk>",
    "unk",
    "nsn",
    "noise",
    "<noise>",
    "laugh",
    "<laugh>",
    "[noise]",
    "[laughter]",
];

/// Labels that mean silence in the formats users bring: MFA's empty intervals and `sil`/`sp`,
/// TIMIT's `h#`/`pau`, `<sil>`; and the non-speech labels (as `sp`).
fn silence_label(label: &str) -> Option<Phone> {
    let l = label.to_ascii_lowercase();
    match l.as_str() {
        "" | "sil" | "silence" | "<sil>" | "sils" | "pau" | "h#" | "#" | "<eps>" => {
            Some(Phone::Sil)
        }
        "sp" | "<sp>" => Some(Phone::Sp),
        _ if NON_SPEECH_LABELS.contains(&l.as_str()) => Some(Phone::Sp),
        _ => None,
    }
}

/// Maps one label to phones; `path`/`line` locate it for errors.
pub fn map_label(
    label: &str,
    mapping: Option<&PhoneMapping>,
    path: &str,
    line: usize,
) -> Result<Vec<Phone>, LabelError> {
    let label = label.trim();
    if let Some(m) = mapping {
        if let Some(p) = m.lookup(label) {
            return Ok(p.clone());
        }
    }
    if let Some(p) = silence_label(label) {
        return Ok(vec![p]);
    }
    match mapping {
        Some(m) if !m.fallback_arpabet => Err(LabelError::NotInMapping {
            path: path.into(),
            line,
            label: label.into(),
            mapping: m.name.clone(),
        }),
        _ => match crate::phonetics::lexicon::parse_arpabet(label.as_bytes()) {
            Some((p, _)) => Ok(vec![p]),
            None => Err(LabelError::UnknownLabel {
                path: path.into(),
                line,
                label: label.into(),
            }),
        },
    }
}
