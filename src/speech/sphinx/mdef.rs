//! The binary model definition (`mdef`, "BMDF"): the base phones, every triphone with its
//! word position, and the senone sequence and transition matrix of each.

use super::ModelFileError;
use std::borrow::Cow;

const NATIVE: u32 = 0x4644_4d42; // "BMDF" read little-endian
const FORMAT_VERSION: u32 = 1;

/// Where a phone sits in its word, as the triphone table distinguishes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WordPos {
    /// Inside a word.
    Internal = 0,
    /// First in a word.
    Begin = 1,
    /// Last in a word.
    End = 2,
    /// The word's only phone.
    Single = 3,
}

impl WordPos {
    pub(crate) const ALL: [WordPos; 4] = [
        WordPos::Internal,
        WordPos::Begin,
        WordPos::End,
        WordPos::Single,
    ];
}

/// One phone of the table: its senone sequence and transition matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhoneEntry {
    /// Its senone sequence.
    pub ssid: u32,
    /// Its transition matrix.
    pub tmat: u32,
}

/// The model definition.
#[derive(Clone, Debug)]
pub struct Mdef {
    /// Base (context-independent) phone names, in id order (`AA`, …, `SIL`, `+NSN+`, …).
    pub ci_names: Vec<String>,
    /// Whether each base phone is a filler (silence, noise).
    pub ci_filler: Vec<bool>,
    /// Emitting states per phone.
    pub n_emit_state: usize,
    /// Senone ids of each senone sequence, `n_emit_state` a sequence.
    pub sseq: Vec<u16>,
    /// Senones in all.
    pub n_sen: usize,
    /// Senones of the base phones (the first ones).
    pub n_ci_sen: usize,
    /// Transition matrices.
    pub n_tmat: usize,
    /// Base phone id of silence.
    pub sil: usize,
    /// The base phone each senone belongs to (its Gaussian codebook in a PTM model).
    pub sen_to_ci: Vec<u16>,
    /// The file itself, from which its context tree and phone table are read where they lie:
    /// copied out (2.8 MB in the shipped model), they cost a short clip's recognition a fifth
    /// of its page faults, and the shipped model's bytes are compiled in anyway.
    bytes: Cow<'static, [u8]>,
    /// Where the context tree starts in `bytes`, and its nodes (8 bytes each): word position,
    /// then base, left and right phone.
    tree_at: usize,
    n_tree: usize,
    /// Where the phone table starts in `bytes`, and its phones (12 bytes each: senone
    /// sequence, transition matrix and four attribute bytes: a base phone's filler flag; a
    /// triphone's word position, base, left and right phone), base phones first.
    table_at: usize,
    n_phone: usize,
}

/// A node of the context tree: its context value and its children (or, at a leaf, the
/// phone id).
#[derive(Clone, Copy, Debug)]
struct TreeNode {
    ctx: i16,
    n_down: i16,
    down_or_pid: i32,
}

/// A phone table record's senone sequence and transition matrix.
fn table_entry(e: &[u8; 12]) -> PhoneEntry {
    PhoneEntry {
        ssid: u32::from_le_bytes([e[0], e[1], e[2], e[3]]),
        tmat: u32::from_le_bytes([e[4], e[5], e[6], e[7]]),
    }
}

/// A phone table record's four attribute bytes.
fn table_info(e: &[u8; 12]) -> [u8; 4] {
    [e[8], e[9], e[10], e[11]]
}

/// A context tree node from its 8 bytes.
fn tree_node(b: &[u8; 8]) -> TreeNode {
    TreeNode {
        ctx: i16::from_le_bytes([b[0], b[1]]),
        n_down: i16::from_le_bytes([b[2], b[3]]),
        down_or_pid: i32::from_le_bytes([b[4], b[5], b[6], b[7]]),
    }
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    file: &'a str,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], ModelFileError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let b: &'a [u8] = self.b;
                let s = &b[self.pos..e];
                self.pos = e;
                Ok(s)
            }
            None => Err(ModelFileError::new(
                self.file,
                format!(
                    "truncated at byte {} ({what}: needs {n} bytes, the file has {} left)",
                    self.pos,
                    self.b.len().saturating_sub(self.pos)
                ),
            )),
        }
    }
    fn u32(&mut self, what: &str) -> Result<u32, ModelFileError> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn count(&mut self, what: &str, max: usize) -> Result<usize, ModelFileError> {
        let v = self.u32(what)? as i32;
        if v < 0 || v as usize > max {
            return Err(ModelFileError::new(
                self.file,
                format!("{what} is {v}, expected 0 to {max}"),
            ));
        }
        Ok(v as usize)
    }
}

impl Mdef {
    /// Reads a little-endian binary mdef (kept, borrowed or owned, to be read from).
    pub fn parse(bytes: impl Into<Cow<'static, [u8]>>, file: &str) -> Result<Mdef, ModelFileError> {
        let owned: Cow<'static, [u8]> = bytes.into();
        let bytes: &[u8] = &owned;
        let err = |m: String| ModelFileError::new(file, m);
        let mut c = Cursor {
            b: bytes,
            pos: 0,
            file,
        };
        let magic = c.u32("magic")?;
        if magic != NATIVE {
            return Err(err(if magic.swap_bytes() == NATIVE {
                "big-endian binary mdef files are not supported".into()
            } else {
                "not a binary Sphinx model definition (no BMDF mark); text mdef files are not read"
                    .into()
            }));
        }
        let version = c.u32("version")?;
        if version > FORMAT_VERSION {
            return Err(err(format!(
                "mdef format version {version}, this build reads version {FORMAT_VERSION}"
            )));
        }
        let hdr_len = c.count("header length", 1 << 20)?;
        c.take(hdr_len, "format description")?;
        let n_ci = c.count("base phone count", 255)?;
        let n_phone = c.count("phone count", 1 << 24)?;
        let n_emit_state = c.count("emitting states", 16)?;
        let n_ci_sen = c.count("base senone count", 1 << 16)?;
        let n_sen = c.count("senone count", 1 << 16)?;
        let n_tmat = c.count("transition matrix count", 1 << 16)?;
        let n_sseq = c.count("senone sequence count", 1 << 24)?;
        let _n_ctx = c.count("context width", 8)?;
        let n_cd_tree = c.count("tree node count", 1 << 26)?;
        let sil_field = c.u32("silence id")?;
        if n_emit_state == 0 {
            return Err(err(
                "phones with different state counts are not supported".into()
            ));
        }
        if n_ci == 0 || n_phone < n_ci {
            return Err(err(format!("{n_phone} phones for {n_ci} base phones")));
        }
        let names_start = c.pos;
        let mut ci_names = Vec::with_capacity(n_ci);
        for i in 0..n_ci {
            let rest = &bytes[c.pos.min(bytes.len())..];
            let end = rest
                .iter()
                .position(|&b| b == 0)
                .ok_or_else(|| err(format!("truncated in the name of base phone {i}")))?;
            ci_names.push(String::from_utf8_lossy(&rest[..end]).into_owned());
            c.pos += end + 1;
        }
        let rel = c.pos - names_start;
        c.pos = names_start + ((rel + 3) & !3);
        let tree_at = c.pos;
        let tree_bytes = c.take(n_cd_tree.saturating_mul(8), "triphone tree")?;
        let table_at = c.pos;
        let table = c.take(n_phone.saturating_mul(12), "phone table")?;
        let (records, _) = table.as_chunks::<12>();
        let sseq_size = c.count("senone sequence table size", 1 << 28)?;
        if sseq_size != n_sseq * n_emit_state {
            return Err(err(format!(
                "senone sequence table holds {sseq_size} ids, expected {n_sseq} × {n_emit_state}"
            )));
        }
        let raw = c.take(sseq_size * 2, "senone sequences")?;
        let sseq: Vec<u16> = raw
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect();
        if let Some(bad) = sseq.iter().find(|&&s| s as usize >= n_sen) {
            return Err(err(format!("senone id {bad} out of range (n_sen {n_sen})")));
        }
        // Each phone's senone sequence and transition matrix, and a triphone's word position
        // and base, left and right phones, which lookups use as indices: in one pass.
        for (i, e) in records.iter().enumerate() {
            let p = table_entry(e);
            if p.ssid as usize >= n_sseq || p.tmat as usize >= n_tmat {
                return Err(err(format!(
                    "phone {i} names senone sequence {} and transition matrix {} (there are {n_sseq} and {n_tmat})",
                    p.ssid, p.tmat
                )));
            }
            let [pos, base, left, right] = table_info(e);
            if i >= n_ci
                && (pos as usize >= WordPos::ALL.len()
                    || [base, left, right].iter().any(|&p| p as usize >= n_ci))
            {
                return Err(err(format!(
                    "phone {i} has word position {pos} and base, left and right phones {base}, {left}, {right} (there are {} positions and {n_ci} base phones)",
                    WordPos::ALL.len()
                )));
            }
        }
        let ci_filler: Vec<bool> = records[..n_ci]
            .iter()
            .map(|e| table_info(e)[0] != 0)
            .collect();
        for (i, t) in tree_bytes
            .as_chunks::<8>()
            .0
            .iter()
            .map(tree_node)
            .enumerate()
        {
            let ok = if t.n_down == 0 {
                // A leaf: a phone id (or none).
                t.down_or_pid < n_phone as i32
            } else {
                t.n_down > 0
                    && (t.down_or_pid as usize).saturating_add(t.n_down as usize) <= n_cd_tree
            };
            if !ok {
                return Err(err(format!(
                    "triphone tree node {i} points outside the file"
                )));
            }
        }
        let sil = ci_names
            .iter()
            .position(|n| n == "SIL")
            .unwrap_or(sil_field as usize);
        if sil >= n_ci {
            return Err(err("no SIL phone".into()));
        }
        // The base phone of each senone, from the sequences that use it (as Sphinx does): the
        // first phone with each sequence settles its senones (137,095 phones share 29,324
        // sequences in the shipped model).
        let mut sen_to_ci = vec![u16::MAX; n_sen];
        let mut sseq_seen = vec![false; n_sseq];
        for (pid, e) in records.iter().enumerate() {
            let p = table_entry(e);
            if std::mem::replace(&mut sseq_seen[p.ssid as usize], true) {
                continue;
            }
            let ci = if pid < n_ci {
                pid
            } else {
                table_info(e)[1] as usize
            };
            for j in 0..n_emit_state {
                let s = sseq[p.ssid as usize * n_emit_state + j] as usize;
                if sen_to_ci[s] == u16::MAX {
                    sen_to_ci[s] = ci as u16;
                }
            }
        }
        if let Some(s) = sen_to_ci.iter().position(|&c| c == u16::MAX) {
            return Err(err(format!("senone {s} belongs to no phone")));
        }
        Ok(Mdef {
            ci_names,
            ci_filler,
            n_emit_state,
            sseq,
            n_sen,
            n_ci_sen,
            n_tmat,
            sil,
            sen_to_ci,
            bytes: owned,
            tree_at,
            n_tree: n_cd_tree,
            table_at,
            n_phone,
        })
    }

    /// Phones in the table: base phones, then triphones.
    pub fn n_phones(&self) -> usize {
        self.n_phone
    }

    /// Phone `pid`'s senone sequence and transition matrix (`pid` below
    /// [`Mdef::n_phones`]).
    pub fn phone(&self, pid: usize) -> PhoneEntry {
        table_entry(self.table_record(pid))
    }

    /// The phone table's records, 12 bytes a phone.
    fn records(&self) -> &[[u8; 12]] {
        self.bytes[self.table_at..][..12 * self.n_phone]
            .as_chunks::<12>()
            .0
    }

    fn table_record(&self, pid: usize) -> &[u8; 12] {
        assert!(pid < self.n_phone, "phone {pid} of {}", self.n_phone);
        &self.records()[pid]
    }

    fn tree_node(&self, i: usize) -> TreeNode {
        tree_node(
            self.bytes[self.tree_at + 8 * i..][..8]
                .try_into()
                .expect("8 bytes"),
        )
    }

    /// The id of base phone `name`.
    pub fn ci_id(&self, name: &str) -> Option<usize> {
        self.ci_names.iter().position(|n| n == name)
    }

    /// The senones of phone `pid`, one an emitting state.
    pub fn senones(&self, pid: usize) -> &[u16] {
        let s = self.phone(pid).ssid as usize * self.n_emit_state;
        &self.sseq[s..s + self.n_emit_state]
    }

    fn exact(&self, base: usize, left: usize, right: usize, pos: WordPos) -> Option<usize> {
        let map = |p: usize| if self.ci_filler[p] { self.sil } else { p };
        // Walk the file's tree: word position, base phone, left, right.
        let ctx = [pos as i16, base as i16, map(left) as i16, map(right) as i16];
        let (mut at, mut len) = (0usize, WordPos::ALL.len().min(self.n_tree));
        for (level, want) in ctx.iter().enumerate() {
            if at.checked_add(len)? > self.n_tree {
                return None;
            }
            let node = (at..at + len)
                .map(|i| self.tree_node(i))
                .find(|n| n.ctx == *want)?;
            if node.n_down == 0 {
                return (level == 3 && node.down_or_pid >= 0).then_some(node.down_or_pid as usize);
            }
            at = node.down_or_pid as usize;
            len = node.n_down as usize;
        }
        None
    }

    /// The phone to use for `base` between `left` and `right` at `pos`: the triphone if the
    /// table has it, else the same triphone at another word position, else with silence for
    /// a context at a word edge, else the base phone — Sphinx's own back-off order.
    pub fn triphone(&self, base: usize, left: usize, right: usize, pos: WordPos) -> usize {
        if self.ci_filler[base] {
            return base;
        }
        if let Some(p) = self.exact(base, left, right, pos) {
            return p;
        }
        if let Some(p) = WordPos::ALL
            .iter()
            .filter(|&&q| q != pos)
            .find_map(|&q| self.exact(base, left, right, q))
        {
            return p;
        }
        let edge_l = matches!(pos, WordPos::Begin | WordPos::Single);
        let edge_r = matches!(pos, WordPos::End | WordPos::Single);
        let l = if self.ci_filler[left] || edge_l {
            self.sil
        } else {
            left
        };
        let r = if self.ci_filler[right] || edge_r {
            self.sil
        } else {
            right
        };
        if (l, r) != (left, right) {
            if let Some(p) = self.exact(base, l, r, pos) {
                return p;
            }
            if let Some(p) = WordPos::ALL
                .iter()
                .filter(|&&q| q != pos)
                .find_map(|&q| self.exact(base, l, r, q))
            {
                return p;
            }
        }
        base
    }

    /// A triphone's base, left and right phone and word position (`None` for base phones).
    pub fn context(&self, pid: usize) -> Option<(usize, usize, usize, WordPos)> {
        if self.is_ci(pid) {
            return None;
        }
        if pid >= self.n_phone {
            return None;
        }
        let i = table_info(self.table_record(pid));
        let pos = *WordPos::ALL.get(i[0] as usize)?;
        Some((i[1] as usize, i[2] as usize, i[3] as usize, pos))
    }

    /// Every phone of the table in id order: its senone sequence and transition matrix, and
    /// for a triphone its base, left and right phone (base phones give `None`). A pass over
    /// the table for a loop over every phone (137,095 in the shipped model), without looking
    /// each one up.
    pub fn phones(&self) -> impl Iterator<Item = (PhoneEntry, Option<(usize, usize, usize)>)> + '_ {
        let n_ci = self.ci_names.len();
        self.records().iter().enumerate().map(move |(pid, e)| {
            let [_, base, left, right] = table_info(e);
            let context = (pid >= n_ci).then_some((base as usize, left as usize, right as usize));
            (table_entry(e), context)
        })
    }

    /// Whether phone `pid` is a base phone.
    pub fn is_ci(&self, pid: usize) -> bool {
        pid < self.ci_names.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Vec<u8> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/en-us");
        std::fs::read(dir.join("mdef")).unwrap()
    }

    #[test]
    fn a_triphone_naming_a_base_phone_the_file_lacks_is_refused_naming_it() {
        let bytes = shipped();
        let m = Mdef::parse(bytes.clone(), "mdef").unwrap();
        let pid = m.ci_names.len() + 7;
        let (_, left, _, _) = m.context(pid).unwrap();
        assert!(left < m.ci_names.len());
        let mut bad = bytes;
        bad[m.table_at + 12 * pid + 10] = 200;
        let e = Mdef::parse(bad, "bad/mdef").unwrap_err().to_string();
        assert!(
            e.contains("bad/mdef") && e.contains(&format!("phone {pid} ")),
            "{e}"
        );
    }

    #[test]
    fn phones_read_in_place_match_the_table() {
        let m = Mdef::parse(shipped(), "mdef").unwrap();
        assert_eq!(m.n_phones(), 137_095);
        for pid in (0..m.n_phones()).step_by(1009) {
            let p = m.phone(pid);
            assert_eq!(m.senones(pid).len(), m.n_emit_state);
            assert!((p.tmat as usize) < m.n_tmat);
            if let Some((b, l, r, pos)) = m.context(pid) {
                assert_eq!(m.triphone(b, l, r, pos), pid);
            }
        }
    }

    #[test]
    fn the_pass_over_the_table_gives_each_phone_as_its_lookup_does() {
        let m = Mdef::parse(shipped(), "mdef").unwrap();
        let mut n = 0;
        for (pid, (entry, context)) in m.phones().enumerate() {
            assert_eq!(entry, m.phone(pid), "phone {pid}");
            assert_eq!(
                context,
                m.context(pid).map(|(b, l, r, _)| (b, l, r)),
                "phone {pid}"
            );
            n += 1;
        }
        assert_eq!(n, m.n_phones());
    }
}
