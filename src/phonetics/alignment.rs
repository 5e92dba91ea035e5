//! `Alignment`: phones with start and end times, the value every label format reads into.

use super::Phone;

/// One labelled interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Its phone.
    pub phone: Phone,
    /// Start time in seconds.
    pub start_s: f64,
    /// End time in seconds.
    pub end_s: f64,
}

impl Segment {
    /// Length in seconds.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }

    /// Centre of the interval.
    pub fn mid_s(&self) -> f64 {
        0.5 * (self.start_s + self.end_s)
    }
}

/// A word spanning segments `first..last+1` of an alignment (optional; from a words tier or text).
#[derive(Clone, Debug, PartialEq)]
pub struct WordSpan {
    /// The word.
    pub text: String,
    /// Its first segment.
    pub first_segment: usize,
    /// One past its last segment.
    pub end_segment: usize,
}

/// Phones with times, in order, tiling `[start, end]` without gaps or overlaps.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Alignment {
    /// The phones in time order, tiling the alignment.
    pub segments: Vec<Segment>,
    /// Word spans when known.
    pub words: Vec<WordSpan>,
}

/// What is wrong with an alignment's times.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignmentError {
    /// The alignment has no segments.
    #[error("alignment is empty")]
    Empty,
    /// A segment does not end after it starts.
    #[error("segment {index} ({phone}) ends at {end_s} s, not after its start {start_s} s")]
    NonPositive {
        /// The segment, counted from 0.
        index: usize,
        /// Its phone.
        phone: Phone,
        /// Start time in seconds.
        start_s: f64,
        /// End time in seconds.
        end_s: f64,
    },
    /// A segment does not start where the previous one ends.
    #[error("segment {index} ({phone}) starts at {start_s} s but the previous one ends at {prev_end_s} s (expected the segments to tile time without gaps or overlaps)")]
    NotContiguous {
        /// The segment, counted from 0.
        index: usize,
        /// Its phone.
        phone: Phone,
        /// Start time in seconds.
        start_s: f64,
        /// End of the previous segment in seconds.
        prev_end_s: f64,
    },
}

impl Alignment {
    /// An alignment of `segments` without word spans.
    pub fn new(segments: Vec<Segment>) -> Self {
        Alignment {
            segments,
            words: Vec::new(),
        }
    }

    /// Start of the first segment in seconds (0 when empty).
    pub fn start_s(&self) -> f64 {
        self.segments.first().map_or(0.0, |s| s.start_s)
    }

    /// End of the last segment in seconds (0 when empty).
    pub fn end_s(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.end_s)
    }

    /// The part between `a` and `b` seconds, shifted to start at 0, tiling `[0, b − a]`: a
    /// segment that crosses an end is cut there, and an end the alignment does not reach is
    /// filled with silence (its last silence lengthened, or one added). Words wholly inside
    /// are kept. For a sentence cut from a long recording, and for a sound a little longer
    /// or shorter than its video.
    pub fn clipped(&self, a: f64, b: f64) -> Alignment {
        let mut segments = Vec::new();
        let mut index = vec![None; self.segments.len()];
        for (k, s) in self.segments.iter().enumerate() {
            let (s0, s1) = (s.start_s.max(a), s.end_s.min(b));
            if s1 - s0 > 1e-9 {
                index[k] = Some(segments.len());
                segments.push(Segment {
                    phone: s.phone,
                    start_s: s0 - a,
                    end_s: s1 - a,
                });
            }
        }
        let len = b - a;
        match segments.last_mut() {
            Some(last) if last.end_s < len - 1e-9 && !last.phone.is_silence() => {
                let start_s = last.end_s;
                segments.push(Segment {
                    phone: Phone::Sil,
                    start_s,
                    end_s: len,
                });
            }
            Some(last) => last.end_s = len,
            None => segments.push(Segment {
                phone: Phone::Sil,
                start_s: 0.0,
                end_s: len,
            }),
        }
        if let Some(first) = segments.first_mut() {
            first.start_s = 0.0;
        }
        // A pause inside the longer speech (`sp`) that a cut leaves at an end is now the
        // utterance's edge: silence.
        for edge in [0, segments.len().saturating_sub(1)] {
            if let Some(s) = segments.get_mut(edge) {
                if s.phone == Phone::Sp {
                    s.phone = Phone::Sil;
                }
            }
        }
        let words = self
            .words
            .iter()
            .filter_map(|w| {
                let first = index[w.first_segment]?;
                let last = index[w.end_segment - 1]?;
                let whole = self.segments[w.first_segment].start_s >= a - 1e-9
                    && self.segments[w.end_segment - 1].end_s <= b + 1e-9;
                whole.then(|| WordSpan {
                    text: w.text.clone(),
                    first_segment: first,
                    end_segment: last + 1,
                })
            })
            .collect();
        Alignment { segments, words }
    }

    /// Length in seconds.
    pub fn duration_s(&self) -> f64 {
        self.end_s() - self.start_s()
    }

    /// The phones of the segments, in order.
    pub fn phones(&self) -> Vec<Phone> {
        self.segments.iter().map(|s| s.phone).collect()
    }

    /// Checks that segments have positive length and tile time (gaps/overlaps within `tol_s`).
    pub fn validate(&self, tol_s: f64) -> Result<(), AlignmentError> {
        if self.segments.is_empty() {
            return Err(AlignmentError::Empty);
        }
        for (i, s) in self.segments.iter().enumerate() {
            if !(s.end_s > s.start_s) {
                return Err(AlignmentError::NonPositive {
                    index: i,
                    phone: s.phone,
                    start_s: s.start_s,
                    end_s: s.end_s,
                });
            }
            if i > 0 {
                let prev = self.segments[i - 1].end_s;
                if (s.start_s - prev).abs() > tol_s {
                    return Err(AlignmentError::NotContiguous {
                        index: i,
                        phone: s.phone,
                        start_s: s.start_s,
                        prev_end_s: prev,
                    });
                }
            }
        }
        Ok(())
    }

    /// Index of the segment that covers time `t_s` (the last one for times at or past the end).
    pub fn segment_at(&self, t_s: f64) -> Option<usize> {
        if self.segments.is_empty() {
            return None;
        }
        let i = self.segments.partition_point(|s| s.end_s <= t_s);
        Some(i.min(self.segments.len() - 1))
    }

    /// Number of frames at `fps` the alignment covers: frame `k` shows time `k / fps`, so this
    /// is `round(end · fps)` frames from time zero.
    pub fn n_frames(&self, fps: f64) -> usize {
        (self.end_s() * fps).round().max(0.0) as usize
    }

    /// The segment index shown by each of `n_frames` frames at `fps` (frame `k` ↦ time `k / fps`).
    pub fn frame_segments(&self, fps: f64, n_frames: usize) -> Vec<usize> {
        (0..n_frames)
            .map(|k| self.segment_at(k as f64 / fps).unwrap_or(0))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(p: Phone, a: f64, b: f64) -> Segment {
        Segment {
            phone: p,
            start_s: a,
            end_s: b,
        }
    }

    #[test]
    fn segment_at_finds_covering_interval() {
        let a = Alignment::new(vec![
            seg(Phone::Sil, 0.0, 0.1),
            seg(Phone::B, 0.1, 0.2),
            seg(Phone::Sil, 0.2, 0.4),
        ]);
        assert_eq!(a.segment_at(0.05), Some(0));
        assert_eq!(a.segment_at(0.1), Some(1));
        assert_eq!(a.segment_at(0.39), Some(2));
        assert_eq!(a.segment_at(9.0), Some(2));
        assert_eq!(a.n_frames(25.0), 10);
    }

    #[test]
    fn clipped_to_a_later_end_lengthens_the_last_silence_and_to_an_earlier_one_cuts() {
        let base = Alignment::new(vec![
            seg(Phone::Sil, 0.0, 0.1),
            seg(Phone::B, 0.1, 0.2),
            seg(Phone::Sil, 0.2, 0.4),
        ]);
        let a = base.clipped(0.0, 0.45);
        assert_eq!(a.segments.len(), 3);
        assert_eq!(a.end_s(), 0.45);
        let a = base.clipped(0.0, 0.15);
        assert_eq!(
            a.segments,
            vec![seg(Phone::Sil, 0.0, 0.1), seg(Phone::B, 0.1, 0.15)]
        );
        // Ending on a phone, a later end adds a silence.
        let a = a.clipped(0.0, 0.3);
        assert_eq!(a.segments[2], seg(Phone::Sil, 0.15, 0.3));
        a.validate(1e-9).unwrap();
        // Word spans: one the end cuts into is dropped with those after it, one wholly
        // before the end kept.
        let mut a = Alignment::new(vec![
            seg(Phone::B, 0.0, 0.1),
            seg(Phone::Aa, 0.1, 0.2),
            seg(Phone::T, 0.2, 0.3),
            seg(Phone::M, 0.3, 0.4),
        ]);
        let word = |text: &str, first_segment, end_segment| WordSpan {
            text: text.into(),
            first_segment,
            end_segment,
        };
        a.words = vec![word("ba", 0, 2), word("t", 2, 3), word("m", 3, 4)];
        let a = a.clipped(0.0, 0.25);
        assert_eq!(a.segments.len(), 3);
        assert_eq!(a.words, vec![word("ba", 0, 2)]);
        // A sentence cut from longer speech: the pauses the cut leaves at its ends are its
        // edges' silence, the one inside stays a pause.
        let long = Alignment::new(vec![
            seg(Phone::B, 0.0, 0.1),
            seg(Phone::Sp, 0.1, 0.4),
            seg(Phone::M, 0.4, 0.5),
            seg(Phone::Sp, 0.5, 0.6),
            seg(Phone::Aa, 0.6, 0.7),
            seg(Phone::Sp, 0.7, 1.0),
        ]);
        let cut = long.clipped(0.2, 0.9);
        let phones: Vec<Phone> = cut.segments.iter().map(|s| s.phone).collect();
        assert_eq!(
            phones,
            [Phone::Sil, Phone::M, Phone::Sp, Phone::Aa, Phone::Sil]
        );
    }

    #[test]
    fn validate_reports_gap() {
        let a = Alignment::new(vec![seg(Phone::Sil, 0.0, 0.1), seg(Phone::B, 0.15, 0.2)]);
        assert!(matches!(
            a.validate(1e-6),
            Err(AlignmentError::NotContiguous { index: 1, .. })
        ));
    }
}
