//! The codec end to end: round trips (decoder output equals the encoder's reconstruction bit
//! for bit), the paper's rates, the better modes' quality, the phone stream, and every kind of
//! bad stream giving its error; plus a deterministic fuzz of the decoder.

use mouthpiece::codec::{self, phones, synthetic, CodecContext, CodecError, Mode, Regenerator};
use mouthpiece::phonetics::{Alignment, Phone, Segment};
use mouthpiece::Params;
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const T: usize = 14;
const FPS: f64 = 25.0;
const FINGERPRINT: u64 = 0x00C0_FFEE_1234_5678;

fn sd() -> Vec<f64> {
    synthetic::mode_sd(T)
}

fn ctx(sd: &[f64]) -> CodecContext<'_> {
    CodecContext {
        mode_sd: sd,
        fingerprint: FINGERPRINT,
        fps: FPS,
    }
}

fn tracks(sd: &[f64]) -> Vec<Params> {
    (0..4)
        .map(|i| synthetic::track(&format!("s{i}"), 500, sd, FPS, 40 + i))
        .collect()
}

fn all_modes() -> Vec<Mode> {
    vec![
        Mode::Float32,
        Mode::Paper1,
        Mode::Paper2,
        Mode::Rd { kbps: 0.9 },
        Mode::Rd { kbps: 1.8 },
    ]
}

/// Mean appearance rate and sd-weighted squared error of a mode over the test tracks.
fn rate_and_error(mode: &Mode, sd: &[f64]) -> (f64, f64) {
    let c = ctx(sd);
    let (mut bits, mut frames, mut err) = (0u64, 0usize, 0.0);
    for tr in tracks(sd) {
        let enc = codec::encode(&tr, &c, mode).unwrap();
        let dec = codec::decode(&enc.bytes, &c).unwrap();
        bits += enc.stats.appearance_bits;
        frames += enc.stats.frames;
        err += codec::param_error(&tr, &dec.params, sd).weighted_sq_err * tr.frames.len() as f64;
    }
    (bits as f64 * FPS / frames as f64, err / frames as f64)
}

#[test]
fn decoder_output_equals_the_encoders_reconstruction_bit_for_bit() {
    let sd = sd();
    let c = ctx(&sd);
    let tr = &tracks(&sd)[0];
    for mode in all_modes() {
        let enc = codec::encode(tr, &c, &mode).unwrap();
        let dec = codec::decode(&enc.bytes, &c).unwrap();
        let rec = codec::reconstruct(tr, &c, &mode).unwrap();
        assert_eq!(dec.params, rec, "{mode}");
        assert_eq!(dec.stats, enc.stats, "{mode}");
        assert_eq!(dec.params.sentence, "s0");
        for (a, b) in dec.params.frames.iter().zip(&rec.frames) {
            for (x, y) in a.c.iter().zip(b.c.iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "{mode}");
            }
        }
    }
}

#[test]
fn encoding_is_deterministic() {
    let sd = sd();
    let c = ctx(&sd);
    let tr = &tracks(&sd)[1];
    for mode in all_modes() {
        let a = codec::encode(tr, &c, &mode).unwrap();
        let b = codec::encode(tr, &c, &mode).unwrap();
        assert_eq!(a.bytes, b.bytes, "{mode}");
    }
}

#[test]
fn float32_costs_the_papers_11_2_kbit_per_second_and_is_exact_to_f32() {
    let sd = sd();
    let (rate, err) = rate_and_error(&Mode::Float32, &sd);
    assert_eq!(rate, 11_200.0);
    assert!(err < 1e-12, "{err}");
}

#[test]
fn paper_modes_land_within_a_quarter_of_the_papers_rates_in_the_papers_quality_order() {
    let sd = sd();
    let (r1, e1) = rate_and_error(&Mode::Paper1, &sd);
    let (r2, e2) = rate_and_error(&Mode::Paper2, &sd);
    assert!((r1 / 3600.0 - 1.0).abs() <= 0.25, "paper1 {r1} bit/s");
    assert!((r2 / 1700.0 - 1.0).abs() <= 0.25, "paper2 {r2} bit/s");
    // paper1 nearly lossless (< 0.1 % of the variance lost), paper2 clearly coarser.
    assert!(e1 < 1e-3, "paper1 error {e1}");
    assert!(e2 > 20.0 * e1, "paper2 error {e2} vs paper1 {e1}");
}

#[test]
fn rd_meets_its_target_rate_from_below() {
    let sd = sd();
    for kbps in [0.3, 0.9, 1.8, 3.0] {
        let (rate, _) = rate_and_error(&Mode::Rd { kbps }, &sd);
        assert!(rate <= kbps * 1000.0 * 1.01, "{kbps}: {rate}");
        assert!(rate >= kbps * 1000.0 * 0.95, "{kbps}: {rate}");
    }
}

#[test]
fn rd_on_a_long_track_searched_on_a_sample_still_meets_its_rate() {
    let sd = sd();
    let c = ctx(&sd);
    let tr = synthetic::track("long", 6000, &sd, FPS, 11);
    for kbps in [0.5, 1.5] {
        let enc = codec::encode(&tr, &c, &Mode::Rd { kbps }).unwrap();
        let rate = enc.stats.bitrate_bps();
        assert!(
            rate <= kbps * 1000.0 && rate >= kbps * 900.0,
            "{kbps}: {rate}"
        );
        let dec = codec::decode(&enc.bytes, &c).unwrap();
        assert_eq!(
            dec.params,
            codec::reconstruct(&tr, &c, &Mode::Rd { kbps }).unwrap()
        );
    }
}

#[test]
fn rd_at_0_9_kbit_per_second_beats_paper2_quality() {
    let sd = sd();
    let (_, e2) = rate_and_error(&Mode::Paper2, &sd);
    let (_, e) = rate_and_error(&Mode::Rd { kbps: 0.9 }, &sd);
    assert!(e < e2, "rd:0.9 {e} vs paper2 {e2}");
}

#[test]
fn pose_is_coded_apart_and_cheaply() {
    let sd = sd();
    let c = ctx(&sd);
    let tr = &tracks(&sd)[2];
    let enc = codec::encode(tr, &c, &Mode::Paper1).unwrap();
    let s = &enc.stats;
    assert_eq!(s.bits, s.appearance_bits + s.pose_bits + s.header_bits);
    assert!(s.pose_bitrate_bps() < 400.0, "{}", s.pose_bitrate_bps());
    let j = s.report();
    assert_eq!(j["mode"], "paper1");
    assert_eq!(j["frames"], 500);
    assert_eq!(j["bitrate_bps"].as_f64().unwrap(), s.bitrate_bps());
    let dec = codec::decode(&enc.bytes, &c).unwrap();
    // Every value within 0.7 of a step (half a step and the dead zone's 0.2) of the
    // landmark displacement it causes: 1/6 px of translation, and the rotation and scale
    // that move the landmarks' RMS radius (scale / √68) by as much.
    let most_px = 0.7 * codec::pose::DEFAULT_STEP_PX + 1e-9;
    let root_n = 68f64.sqrt();
    for (a, b) in tr.frames.iter().zip(&dec.params.frames) {
        let radius = a.pose.scale / root_n;
        assert!((a.pose.tx_px - b.pose.tx_px).abs() <= most_px);
        assert!((a.pose.ty_px - b.pose.ty_px).abs() <= most_px);
        assert!(radius * (a.pose.rotation_rad - b.pose.rotation_rad).abs() <= most_px * 1.001);
        assert!((a.pose.scale - b.pose.scale).abs() / root_n <= most_px * 1.001);
    }
}

#[test]
fn modes_parse_from_their_names() {
    assert_eq!("paper1".parse::<Mode>().unwrap(), Mode::Paper1);
    assert_eq!("rd:0.9".parse::<Mode>().unwrap(), Mode::Rd { kbps: 0.9 });
    assert_eq!(
        "phones".parse::<Mode>().unwrap(),
        Mode::Phones { residual: false }
    );
    let e = "mpeg".parse::<Mode>().unwrap_err();
    assert!(e.contains("float32"), "{e}");
    assert!("rd:-1".parse::<Mode>().is_err());
}

#[test]
fn an_empty_track_round_trips() {
    let sd = sd();
    let c = ctx(&sd);
    let tr = Params {
        sentence: "empty".into(),
        frames: vec![],
    };
    for mode in all_modes() {
        let enc = codec::encode(&tr, &c, &mode).unwrap();
        let dec = codec::decode(&enc.bytes, &c).unwrap();
        assert!(dec.params.frames.is_empty());
        assert_eq!(enc.stats.bitrate_bps(), 0.0);
    }
}

#[test]
fn bad_input_is_refused_with_the_frame_named() {
    let sd = sd();
    let c = ctx(&sd);
    let mut tr = tracks(&sd)[0].clone();
    tr.frames[7].c[3] = f64::NAN;
    let e = codec::encode(&tr, &c, &Mode::Paper1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 7") && e.contains("c4"), "{e}");
    let mut tr = tracks(&sd)[0].clone();
    tr.frames[2].c = DVector::zeros(3);
    let e = codec::encode(&tr, &c, &Mode::Rd { kbps: 1.0 })
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 2"), "{e}");
}

fn good_stream(sd: &[f64], mode: &Mode) -> Vec<u8> {
    let tr = synthetic::track("g", 60, sd, FPS, 9);
    codec::encode(&tr, &ctx(sd), mode).unwrap().bytes
}

#[test]
fn an_absurd_frame_rate_is_refused() {
    let sd = sd();
    // "MPFS" | version u16 | fingerprint u64 | t u16 | fps f64 at byte 16.
    for fps in [1e-300, 0.0, -25.0, f64::NAN, 1e9] {
        let mut bytes = good_stream(&sd, &Mode::Paper2);
        bytes[16..24].copy_from_slice(&fps.to_le_bytes());
        reseal(&mut bytes);
        let e = codec::decode(&bytes, &ctx(&sd)).unwrap_err().to_string();
        assert!(e.contains("frame rate"), "{fps}: {e}");
    }
}

#[test]
fn a_stream_for_another_model_is_refused() {
    let sd = sd();
    let bytes = good_stream(&sd, &Mode::Paper1);
    let other = CodecContext {
        fingerprint: 1,
        ..ctx(&sd)
    };
    let e = codec::decode(&bytes, &other).unwrap_err();
    assert!(matches!(e, CodecError::WrongModel { .. }), "{e}");
    let sd13 = &sd[..13];
    let e = codec::decode(&bytes, &ctx(sd13)).unwrap_err();
    assert!(
        matches!(
            e,
            CodecError::ModeCount {
                stream: 14,
                model: 13
            }
        ),
        "{e}"
    );
}

#[test]
fn a_foreign_file_is_refused_by_its_magic_number() {
    let sd = sd();
    let e = codec::decode(b"\x89PNG\r\n\x1a\n....", &ctx(&sd)).unwrap_err();
    assert!(matches!(e, CodecError::BadMagic { .. }), "{e}");
    assert!(e.to_string().contains("MPFS"));
    let e = codec::decode(b"", &ctx(&sd)).unwrap_err();
    assert!(matches!(e, CodecError::BadMagic { .. }), "{e}");
}

#[test]
fn a_stream_of_another_version_is_refused() {
    let sd = sd();
    let mut bytes = good_stream(&sd, &Mode::Paper2);
    bytes[4] = 9;
    let e = codec::decode(&bytes, &ctx(&sd)).unwrap_err();
    assert!(
        matches!(
            e,
            CodecError::Version {
                found: 9,
                expected: 2
            }
        ),
        "{e}"
    );
}

#[test]
fn every_truncation_and_every_flipped_bit_is_detected() {
    let sd = sd();
    let c = ctx(&sd);
    for mode in all_modes() {
        let bytes = good_stream(&sd, &mode);
        for len in 0..bytes.len() {
            assert!(
                codec::decode(&bytes[..len], &c).is_err(),
                "{mode} len {len}"
            );
        }
        for bit in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[bit / 8] ^= 0x80 >> (bit % 8);
            assert!(codec::decode(&b, &c).is_err(), "{mode} bit {bit}");
        }
    }
}

#[test]
fn a_damaged_stream_names_the_checksum_and_its_offset() {
    let sd = sd();
    let mut bytes = good_stream(&sd, &Mode::Rd { kbps: 1.0 });
    let n = bytes.len();
    bytes[n / 2] ^= 0x10;
    let e = codec::decode(&bytes, &ctx(&sd)).unwrap_err().to_string();
    assert!(
        e.contains("CRC-32") && e.contains(&format!("byte {}", n - 4)),
        "{e}"
    );
}

/// Re-seals a mutated stream with a valid CRC so the parser behind the checksum is exercised.
fn reseal(b: &mut [u8]) {
    if b.len() >= 10 {
        let n = b.len() - 4;
        let crc = crc32fast::hash(&b[..n]);
        b[n..].copy_from_slice(&crc.to_le_bytes());
    }
}

struct ToyRegen {
    t: usize,
}

impl Regenerator for ToyRegen {
    fn generate(
        &self,
        a: &Alignment,
        n: usize,
    ) -> Result<Vec<DVector<f64>>, codec::RegeneratorError> {
        let seg = a.frame_segments(FPS, n);
        Ok(seg
            .iter()
            .map(|&s| {
                let p = a.segments[s].phone.index() as f64;
                DVector::from_fn(self.t, |k, _| (p - 20.0) * 10.0 / (k as f64 + 1.0))
            })
            .collect())
    }
}

/// What the fuzz saw: every input ends as an error or a decoded track (a panic fails the
/// test); `parsed_errors` counts the errors found behind a valid checksum, by the parser.
struct FuzzCounts {
    errors: usize,
    parsed_errors: usize,
    decoded: usize,
}

fn fuzz(iterations: usize, seed: u64) -> FuzzCounts {
    let sd = sd();
    let c = ctx(&sd);
    let regen = ToyRegen { t: T };
    let mut seeds: Vec<Vec<u8>> = all_modes().iter().map(|m| good_stream(&sd, m)).collect();
    seeds.push(
        codec::encode_phones(&alignment(40, 3), None, &c)
            .unwrap()
            .bytes,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut errors, mut parsed_errors, mut decoded) = (0, 0, 0);
    for i in 0..iterations {
        let mut b = seeds[i % seeds.len()].clone();
        match rng.random_range(0..4u32) {
            0 => {
                let len = rng.random_range(0..b.len());
                b.truncate(len);
            }
            1 => {
                for _ in 0..rng.random_range(1..4) {
                    let j = rng.random_range(0..b.len());
                    b[j] ^= 1 << rng.random_range(0..8);
                }
            }
            2 => {
                for _ in 0..rng.random_range(1..4) {
                    let j = rng.random_range(0..b.len());
                    b[j] = rng.random();
                }
                reseal(&mut b);
            }
            _ => {
                let j = rng.random_range(6..b.len());
                b[j] = rng.random();
                if rng.random_bool(0.5) {
                    b.truncate(rng.random_range(j..b.len()).max(10));
                }
                reseal(&mut b);
            }
        }
        match codec::decode_with(&b, &c, Some(&regen)) {
            Err(e) => {
                assert!(!e.to_string().is_empty());
                errors += 1;
                if !matches!(
                    e,
                    CodecError::Checksum { .. }
                        | CodecError::BadMagic { .. }
                        | CodecError::Truncated { .. }
                ) {
                    parsed_errors += 1;
                }
            }
            Ok(d) => {
                assert_eq!(d.params.frames.len(), d.stats.frames);
                for f in &d.params.frames {
                    assert_eq!(f.c.len(), T);
                    assert!(f.c.iter().all(|v| v.is_finite()));
                    assert!(f.pose.to_array().iter().all(|v| v.is_finite()));
                }
                decoded += 1;
            }
        }
    }
    FuzzCounts {
        errors,
        parsed_errors,
        decoded,
    }
}

#[test]
fn the_decoder_survives_twenty_thousand_mutated_streams() {
    let FuzzCounts {
        errors,
        parsed_errors,
        decoded,
    } = fuzz(20_000, 0xF022);
    // Most mutations are caught; the resealed ones reach the parser behind the checksum,
    // which refuses some and decodes others to finite tracks (checked inside `fuzz`).
    assert!(errors > 15_000, "{errors} errors, {decoded} decoded");
    assert!(
        parsed_errors > 500,
        "{parsed_errors} parser errors of {errors}"
    );
    assert!(
        decoded > 0,
        "no mutated stream decoded: the reseal does not reach the parser"
    );
}

/// Long fuzz run: `cargo test --test codec -- --ignored --nocapture`.
#[test]
#[ignore]
fn the_decoder_survives_two_million_mutated_streams() {
    let start = std::time::Instant::now();
    let FuzzCounts {
        errors,
        parsed_errors,
        decoded,
    } = fuzz(2_000_000, 0xBEEF);
    println!(
        "fuzz: 2,000,000 inputs, {errors} errors ({parsed_errors} behind a valid checksum), {decoded} decoded, {:.1} s",
        start.elapsed().as_secs_f64()
    );
    assert!(parsed_errors > 0 && decoded > 0);
}

/// A speech-like alignment: `n` phones of 40–200 ms between silences.
fn alignment(n: usize, seed: u64) -> Alignment {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let speech: Vec<Phone> = Phone::ALL
        .iter()
        .copied()
        .filter(|p| !p.is_silence())
        .collect();
    let mut segs = Vec::new();
    let mut t = 0.0;
    for i in 0..n {
        let phone = if i == 0 || i + 1 == n {
            Phone::Sil
        } else {
            speech[rng.random_range(0..speech.len())]
        };
        let d: f64 = if phone == Phone::Sil {
            0.3
        } else {
            rng.random_range(0.04..0.16)
        };
        segs.push(Segment {
            phone,
            start_s: t,
            end_s: t + d,
        });
        t += d;
    }
    Alignment::new(segs)
}

#[test]
fn the_phone_stream_round_trips_its_phones_and_costs_under_300_bits_per_second() {
    let sd = sd();
    let c = ctx(&sd);
    let al = alignment(120, 5);
    let enc = codec::encode_phones(&al, None, &c).unwrap();
    let rate = enc.stats.bitrate_bps();
    // About ten phones a second here: some 8 bits a phone, phone and duration together.
    assert!((40.0..=300.0).contains(&rate), "{rate} bit/s");
    let regen = ToyRegen { t: T };
    let dec = codec::decode_with(&enc.bytes, &c, Some(&regen)).unwrap();
    let n = al.n_frames(FPS);
    let on_grid = phones::on_frames(&al, FPS, n).unwrap();
    assert_eq!(dec.alignment.as_ref().unwrap(), &on_grid);
    assert_eq!(dec.alignment.unwrap().phones(), al.phones());
    let expect = regen.generate(&on_grid, n).unwrap();
    for (f, e) in dec.params.frames.iter().zip(&expect) {
        assert_eq!(&f.c, e);
    }
    let e = codec::decode(&enc.bytes, &c).unwrap_err();
    assert!(matches!(e, CodecError::NeedsRegenerator), "{e}");
}

#[test]
fn the_phone_stream_residual_brings_the_track_closer() {
    let sd = sd();
    let c = ctx(&sd);
    let al = alignment(60, 8);
    let n = al.n_frames(FPS);
    let regen = ToyRegen { t: T };
    let truth = synthetic::track("r", n, &sd, FPS, 77);
    let grid = phones::on_frames(&al, FPS, n).unwrap();
    let gen = regen.generate(&grid, n).unwrap();
    let mut residual = truth.clone();
    for (f, g) in residual.frames.iter_mut().zip(&gen) {
        f.c -= g;
    }
    let plain = codec::encode_phones(&al, None, &c).unwrap();
    let with = codec::encode_phones(&al, Some(&residual), &c).unwrap();
    assert_eq!(with.stats.mode, "phones+residual");
    let d0 = codec::decode_with(&plain.bytes, &c, Some(&regen)).unwrap();
    let d1 = codec::decode_with(&with.bytes, &c, Some(&regen)).unwrap();
    let e0 = codec::param_error(&truth, &d0.params, &sd).weighted_sq_err;
    let e1 = codec::param_error(&truth, &d1.params, &sd).weighted_sq_err;
    assert!(e1 < 0.5 * e0, "{e1} vs {e0}");
    assert!(with.stats.bitrate_bps() > plain.stats.bitrate_bps());
}

#[test]
fn rd_comes_within_a_tenth_of_paper1_quality_at_1_8_kbit_per_second_and_passes_it_at_2() {
    let sd = sd();
    let (r1, e1) = rate_and_error(&Mode::Paper1, &sd);
    let (r, e) = rate_and_error(&Mode::Rd { kbps: 1.8 }, &sd);
    let (r2, e2) = rate_and_error(&Mode::Rd { kbps: 2.0 }, &sd);
    println!("paper1 {r1:.0} bit/s err {e1:.4e}; rd {r:.0} bit/s err {e:.4e}; rd {r2:.0} bit/s err {e2:.4e}");
    assert!(e < 1.1 * e1, "rd:1.8 {e} vs paper1 {e1}");
    assert!(e2 < e1, "rd:2.0 {e2} vs paper1 {e1}");
    assert!(r2 <= 0.61 * r1);
}

/// The intervals of a long-format TextGrid's first tier (empty text = silence), with a
/// leading silence from time 0 if the tier starts later.
fn read_phone_tier(text: &str) -> Alignment {
    let mut segs: Vec<Segment> = Vec::new();
    let (mut xmin, mut xmax) = (None, None);
    let mut in_intervals = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with("intervals [") {
            in_intervals = true;
            continue;
        }
        if !in_intervals {
            continue;
        }
        let val = |l: &str| l.split('=').nth(1).unwrap().trim().to_string();
        if line.starts_with("xmin") {
            xmin = Some(val(line).parse::<f64>().unwrap());
        } else if line.starts_with("xmax") {
            xmax = Some(val(line).parse::<f64>().unwrap());
        } else if line.starts_with("text") {
            let t = val(line).trim_matches('"').to_string();
            let (a, b) = (xmin.take().unwrap(), xmax.take().unwrap());
            // The file labels one interval "PT" (p then t): such a pair of phones splits the
            // interval in two halves.
            let phones: Vec<Phone> = if t.is_empty() {
                vec![Phone::Sil]
            } else if let Some(p) = Phone::parse(&t) {
                vec![p]
            } else {
                (1..t.len())
                    .find_map(|i| Some(vec![Phone::parse(&t[..i])?, Phone::parse(&t[i..])?]))
                    .unwrap_or_else(|| panic!("label {t:?} is not a phone or a pair of phones"))
            };
            let step = (b - a) / phones.len() as f64;
            for (i, phone) in phones.into_iter().enumerate() {
                segs.push(Segment {
                    phone,
                    start_s: a + i as f64 * step,
                    end_s: a + (i + 1) as f64 * step,
                });
            }
        }
    }
    if segs[0].start_s > 0.0 {
        let end = segs[0].start_s;
        segs.insert(
            0,
            Segment {
                phone: Phone::Sil,
                start_s: 0.0,
                end_s: end,
            },
        );
    }
    Alignment::new(segs)
}

#[test]
fn the_phone_stream_of_a_real_alignment_costs_about_a_hundred_bits_per_second() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/bobby-phones-arpabet.TextGrid"
    ))
    .unwrap();
    let al = read_phone_tier(&text);
    let sd = sd();
    let c = ctx(&sd);
    let enc = codec::encode_phones(&al, None, &c).unwrap();
    let rate = enc.stats.bitrate_bps();
    println!(
        "bobby: {} phones, {} frames, {} appearance bits, {rate:.0} bit/s, {} bits in all",
        al.segments.len(),
        enc.stats.frames,
        enc.stats.appearance_bits,
        enc.stats.bits
    );
    assert!((50.0..=300.0).contains(&rate), "{rate}");
    let dec = codec::decode_with(&enc.bytes, &c, Some(&ToyRegen { t: T })).unwrap();
    assert_eq!(dec.alignment.unwrap().phones(), al.phones());
}

/// RMS error of a decoded track's c against the original's, in each mode's s.d.
fn c_error_sd(decoded: &Params, original: &Params, sd: &[f64]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0.0;
    for (d, o) in decoded.frames.iter().zip(&original.frames) {
        for (k, s) in sd.iter().enumerate() {
            sum += ((d.c[k] - o.c[k]) / s).powi(2);
            n += 1.0;
        }
    }
    (sum / n).sqrt()
}

#[test]
fn a_version_1_stream_still_decodes_as_well_as_its_version_2_successor() {
    // The fuzz corpus keeps the rd seed as version 1 wrote it (5 header bytes a mode).
    let sd = sd();
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fuzz/corpus/stream/seed-rd_1-v1.mpfs"
    );
    let old = std::fs::read(path).unwrap();
    assert_eq!(u16::from_le_bytes([old[4], old[5]]), 1);
    let original = synthetic::track("s", 12, &sd, FPS, 3);
    let d1 = codec::decode(&old, &ctx(&sd)).unwrap();
    assert_eq!(d1.params.frames.len(), 12);
    let new = codec::encode(&original, &ctx(&sd), &"rd:1.0".parse().unwrap()).unwrap();
    assert_eq!(u16::from_le_bytes([new.bytes[4], new.bytes[5]]), 2);
    let d2 = codec::decode(&new.bytes, &ctx(&sd)).unwrap();
    let (e1, e2) = (
        c_error_sd(&d1.params, &original, &sd),
        c_error_sd(&d2.params, &original, &sd),
    );
    eprintln!(
        "version 1: {} bytes, error {e1:.3} sd; version 2: {} bytes, error {e2:.3} sd",
        old.len(),
        new.bytes.len()
    );
    assert!(
        new.bytes.len() < old.len(),
        "{} vs {}",
        new.bytes.len(),
        old.len()
    );
    assert!(e2 < e1 * 1.1 + 0.01, "{e2} vs {e1}");
}

#[test]
fn an_rd_mode_mask_sending_modes_the_model_lacks_is_refused() {
    let sd = sd();
    let bytes = good_stream(&sd, &Mode::Rd { kbps: 1.8 });
    // The header's sentence name (its length at byte 29) is followed by the rd step (an f32)
    // and the mask of the modes sent.
    let name_len = bytes[29] as usize;
    let mask_at = 30 + name_len + 4;
    let mut body = bytes[..bytes.len() - 4].to_vec();
    body[mask_at + 1] |= 0x80; // bit 15: mode 16 of a 14-mode model
    let crc = crc32fast::hash(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    let e = codec::decode(&body, &ctx(&sd)).unwrap_err().to_string();
    assert!(e.contains("past the model's 14"), "{e}");
}

#[test]
fn a_stream_cut_short_says_how_long_its_header_declares_it() {
    let sd = sd();
    for mode in all_modes() {
        let bytes = good_stream(&sd, &mode);
        let cut = &bytes[..bytes.len() - 9];
        match codec::decode(cut, &ctx(&sd)).unwrap_err() {
            CodecError::Cut { length, declared } => {
                assert_eq!((length, declared), (bytes.len() - 9, bytes.len()), "{mode}")
            }
            e => panic!("{mode}: {e}"),
        }
    }
    // A damaged byte (not a cut) is still the checksum's news.
    let mut bytes = good_stream(&sd, &Mode::Paper2);
    let n = bytes.len();
    bytes[n - 10] ^= 1;
    let e = codec::decode(&bytes, &ctx(&sd)).unwrap_err();
    assert!(matches!(e, CodecError::Checksum { .. }), "{e}");
}
