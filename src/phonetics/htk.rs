//! HTK label files (`start end label`, times in 100 ns units).

use super::Alignment;

/// HTK time units per second (100 ns).
pub const HTK_UNITS_PER_S: f64 = 1e7;

/// Converts seconds to HTK units, rounded to the nearest unit.
pub fn seconds_to_htk(t_s: f64) -> i64 {
    (t_s * HTK_UNITS_PER_S).round() as i64
}

/// The alignment as HTK `.lab` text, one `start end phone` line a segment.
pub fn to_lab_string(alignment: &Alignment) -> String {
    let mut out = String::new();
    for s in &alignment.segments {
        out.push_str(&format!(
            "{} {} {}\n",
            seconds_to_htk(s.start_s),
            seconds_to_htk(s.end_s),
            s.phone.name()
        ));
    }
    out
}
