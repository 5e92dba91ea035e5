//! Speech animation on a toy coarticulating talker: training, generation, the baselines, the
//! evaluation, the model section and the errors.

mod toy_talker;

use mouthpiece::animate::talking_head::linear_gap;
use mouthpiece::animate::{
    generate, AnimateError, Generator, PhoneModelOptions, PhoneModels, StreamOptions, TrainExample,
    TrajectoryStream,
};
use mouthpiece::eval::synthesis::{self, evaluate, EvalRow, EvalSentence};
use mouthpiece::geometry::landmarks::inner_lip_aperture_px;
use mouthpiece::{Alignment, Phone, Segment};
use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;
use toy_talker::{FPS, N_MODES};

type Corpus = Vec<(Alignment, Vec<DVector<f64>>)>;

fn train_set() -> &'static (Corpus, PhoneModels) {
    static SET: OnceLock<(Corpus, PhoneModels)> = OnceLock::new();
    SET.get_or_init(|| {
        let corpus = toy_talker::corpus(150, 1);
        let examples: Vec<TrainExample> = corpus
            .iter()
            .map(|(a, c)| TrainExample::new(a, c))
            .collect();
        let models = PhoneModels::train(&examples, FPS, &PhoneModelOptions::default()).unwrap();
        (corpus, models)
    })
}

fn models() -> &'static PhoneModels {
    &train_set().1
}

/// `m`'s rows on the 20 held-out toy sentences (PSNR only when `render`).
fn held_out_eval(m: &PhoneModels, render: bool) -> Vec<EvalRow> {
    let test = toy_talker::corpus(20, 999);
    let sentences: Vec<EvalSentence> = test
        .iter()
        .map(|(a, c)| EvalSentence {
            alignment: a,
            truth_c: c,
        })
        .collect();
    let renderer: &synthesis::RenderFn = &toy_talker::render;
    evaluate(
        m,
        &sentences,
        FPS,
        &toy_talker::shape_of,
        render.then_some(renderer),
    )
}

fn held_out_rows() -> &'static Vec<EvalRow> {
    static ROWS: OnceLock<Vec<EvalRow>> = OnceLock::new();
    ROWS.get_or_init(|| held_out_eval(models(), true))
}

fn row(g: &str) -> &'static EvalRow {
    held_out_rows().iter().find(|r| r.generator == g).unwrap()
}

fn seg(phone: Phone, start_s: f64, end_s: f64) -> Segment {
    Segment {
        phone,
        start_s,
        end_s,
    }
}

#[test]
fn mlpg_beats_both_baselines_on_every_metric_of_held_out_sentences() {
    let (m, st, sp) = (row("mlpg"), row("steps"), row("spline"));
    eprintln!("{:#?}", held_out_rows());
    for b in [st, sp] {
        assert!(
            m.rmse_c < b.rmse_c,
            "rmse {} vs {} ({})",
            m.rmse_c,
            b.rmse_c,
            b.generator
        );
        assert!(
            m.mouth_lmd_px < b.mouth_lmd_px,
            "lmd {} vs {}",
            m.mouth_lmd_px,
            b.mouth_lmd_px
        );
        assert!(
            m.aperture_corr > b.aperture_corr,
            "corr {} vs {}",
            m.aperture_corr,
            b.aperture_corr
        );
        assert!(m.psnr_db > b.psnr_db, "psnr {} vs {}", m.psnr_db, b.psnr_db);
    }
    assert!(
        m.aperture_corr >= 0.9,
        "aperture correlation {}",
        m.aperture_corr
    );
    assert!(
        m.mouth_lmd_px <= 1.5,
        "mouth landmark error {} px",
        m.mouth_lmd_px
    );
}

#[test]
fn mlpg_closes_the_lips_in_every_held_out_bilabial() {
    let m = row("mlpg");
    assert!(m.bilabial_max_aperture_px.is_finite());
    assert!(
        m.bilabial_max_aperture_px <= 1.0,
        "worst bilabial aperture {} px",
        m.bilabial_max_aperture_px
    );
}

#[test]
fn bilabial_metric_is_the_worst_of_the_per_segment_minima() {
    let a = Alignment::new(vec![
        seg(Phone::Sil, 0.0, 0.12),
        seg(Phone::M, 0.12, 0.24),
        seg(Phone::Aa, 0.24, 0.36),
        seg(Phone::B, 0.36, 0.48),
    ]);
    // Frames at 25 fps: 0–2 sil, 3–5 m, 6–8 aa, 9–11 b.
    let ap = vec![vec![
        5.0, 5.0, 5.0, 3.0, 0.5, 2.0, 6.0, 6.0, 6.0, 4.0, 1.5, 0.2,
    ]];
    let worst = synthesis::bilabial_max_aperture_px(&[&a], &ap, FPS);
    assert_eq!(worst, 0.5);
}

#[test]
fn section_round_trip_is_exact() {
    let m = models();
    let bytes = m.write_section();
    let back = PhoneModels::read_section(&bytes).unwrap();
    assert_eq!(&back, m);
    assert_eq!(back.write_section(), bytes);
}

#[test]
fn training_is_deterministic() {
    let corpus = toy_talker::corpus(20, 5);
    let ex: Vec<TrainExample> = corpus
        .iter()
        .map(|(a, c)| TrainExample::new(a, c))
        .collect();
    let a = PhoneModels::train(&ex, FPS, &PhoneModelOptions::default()).unwrap();
    let b = PhoneModels::train(&ex, FPS, &PhoneModelOptions::default()).unwrap();
    assert_eq!(a.write_section(), b.write_section());
}

#[test]
fn damaged_sections_are_refused_without_panicking() {
    let bytes = models().write_section();
    for cut in [0, 3, 10, bytes.len() / 2, bytes.len() - 1] {
        assert!(
            PhoneModels::read_section(&bytes[..cut]).is_err(),
            "cut at {cut}"
        );
    }
    let mut wrong_version = bytes.clone();
    wrong_version[0] = 7;
    let err = PhoneModels::read_section(&wrong_version).unwrap_err();
    assert!(err.to_string().contains("version 7"), "{err}");
    // Flip bytes all over: every outcome is an error or a model, never a panic.
    for i in (0..bytes.len()).step_by(97) {
        let mut b = bytes.clone();
        b[i] ^= 0xA5;
        let _ = PhoneModels::read_section(&b);
    }
}

#[test]
fn unseen_phone_and_unseen_triphones_still_generate() {
    // `zh` never occurs in the toy corpus; `ng` after `sil` is an unseen context too.
    let a = Alignment::new(vec![
        seg(Phone::Sil, 0.0, 0.2),
        seg(Phone::Ng, 0.2, 0.3),
        seg(Phone::Zh, 0.3, 0.42),
        seg(Phone::Uw, 0.42, 0.6),
        seg(Phone::Zh, 0.6, 0.7),
        seg(Phone::Sil, 0.7, 0.9),
    ]);
    for g in [Generator::Mlpg, Generator::Steps, Generator::Spline] {
        let c = generate(models(), &a, FPS, a.n_frames(FPS), g).unwrap();
        assert_eq!(c.len(), a.n_frames(FPS));
        assert!(c
            .iter()
            .all(|v| v.len() == N_MODES && v.iter().all(|x| x.is_finite())));
    }
    // `zh` backs off by features to the rounded postalveolars: in the same context it is
    // more rounded than the unrounded alveolar `z`.
    let with = |p: Phone| {
        let mut b = a.clone();
        b.segments[2].phone = p;
        let c = generate(models(), &b, FPS, b.n_frames(FPS), Generator::Mlpg).unwrap();
        (8..=10).map(|k| c[k][1]).sum::<f64>() / 3.0 // the frames showing segment 2
    };
    let (zh, z) = (with(Phone::Zh), with(Phone::Z));
    assert!(zh > z + 0.1, "rounding of zh {zh}, of z {z}");
}

#[test]
fn generation_covers_exactly_the_requested_frames() {
    let (corpus, m) = train_set();
    let (a, _) = &corpus[0];
    for n in [1, a.n_frames(FPS), a.n_frames(FPS) + 7] {
        assert_eq!(generate(m, a, FPS, n, Generator::Mlpg).unwrap().len(), n);
    }
    assert!(generate(m, a, FPS, 0, Generator::Spline)
        .unwrap()
        .is_empty());
}

#[test]
fn mlpg_trajectory_is_smoother_than_steps() {
    let (corpus, m) = train_set();
    let (a, _) = &corpus[3];
    let n = a.n_frames(FPS);
    let jerk = |c: &[DVector<f64>]| -> f64 {
        c.windows(3)
            .map(|w| (&w[2] - 2.0 * &w[1] + &w[0]).norm_squared())
            .sum()
    };
    let ml = generate(m, a, FPS, n, Generator::Mlpg).unwrap();
    let st = generate(m, a, FPS, n, Generator::Steps).unwrap();
    assert!(jerk(&ml) < jerk(&st), "{} vs {}", jerk(&ml), jerk(&st));
}

#[test]
fn models_are_context_dependent_and_summarised() {
    let s = models().summary();
    let (clusters, contexts) = (s.clusters as u64, s.contexts_seen);
    assert!(clusters > 3 * 20, "{s:?}");
    assert!(clusters < contexts, "{s:?}");
    assert_eq!(s.n_modes, N_MODES);
    // The one phone the corpus never has backs off to its nearest neighbour by features.
    assert_eq!(
        s.middle_state_backoff,
        std::collections::BTreeMap::from([("zh".to_string(), "sh".to_string())])
    );
    assert_eq!(s.states, 3);
    // Clustering by context pays on held-out sentences: the same data with no splits allowed
    // (one Gaussian per phone and state: monophones) generates worse trajectories.
    let (corpus, _) = train_set();
    let ex: Vec<TrainExample> = corpus
        .iter()
        .map(|(a, c)| TrainExample::new(a, c))
        .collect();
    let mono_opts = PhoneModelOptions {
        mdl_factor: 1e12,
        ..PhoneModelOptions::default()
    };
    let mono = PhoneModels::train(&ex, FPS, &mono_opts).unwrap();
    assert_eq!(mono.summary().clusters, mono.summary().trees);
    let mono_rows = held_out_eval(&mono, false);
    let (tri, mono_mlpg) = (row("mlpg").rmse_c, mono_rows[0].rmse_c);
    assert!(
        tri < mono_mlpg,
        "triphone rmse {tri}, monophone rmse {mono_mlpg}"
    );
}

#[test]
fn mean_durations_come_from_training_and_back_off_for_unseen_phones() {
    let m = models();
    let v = m.mean_duration_s(Phone::Aa);
    assert!((0.09..0.2).contains(&v), "{v}");
    let zh = m.mean_duration_s(Phone::Zh);
    assert!((0.045..0.11).contains(&zh), "{zh}");
}

#[test]
fn bad_training_input_gives_clear_errors() {
    let (corpus, _) = train_set();
    let (a, c) = &corpus[0];
    let opts = PhoneModelOptions::default();
    assert!(matches!(
        PhoneModels::train(&[], FPS, &opts),
        Err(AnimateError::NoTrainingData)
    ));
    let empty = Alignment::default();
    let err = PhoneModels::train(&[TrainExample::new(&empty, c)], FPS, &opts).unwrap_err();
    let msg = mouthpiece::error_chain(&err);
    assert!(msg.contains("alignment is empty"), "{msg}");
    let short = &c[..c.len() / 2];
    let err = PhoneModels::train(&[TrainExample::new(a, short)], FPS, &opts).unwrap_err();
    assert!(
        matches!(err, AnimateError::FrameCount { example: 0, .. }),
        "{err}"
    );
    let mut mixed = c.clone();
    mixed[4] = DVector::zeros(N_MODES + 1);
    let err = PhoneModels::train(&[TrainExample::new(a, &mixed)], FPS, &opts).unwrap_err();
    assert!(
        matches!(
            err,
            AnimateError::ModeCount {
                frame: 4,
                expected: 4,
                found: 5,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("frame 4"), "{err}");
    let mut nan = c.clone();
    nan[2][0] = f64::NAN;
    assert!(matches!(
        PhoneModels::train(&[TrainExample::new(a, &nan)], FPS, &opts),
        Err(AnimateError::NotFinite { frame: 2, .. })
    ));
    assert!(matches!(
        PhoneModels::train(&[TrainExample::new(a, c)], 0.0, &opts),
        Err(AnimateError::BadFps(_))
    ));
}

#[test]
fn bad_generation_input_gives_clear_errors() {
    let m = models();
    let err = generate(m, &Alignment::default(), FPS, 10, Generator::Mlpg).unwrap_err();
    let msg = mouthpiece::error_chain(&err);
    assert!(msg.contains("empty"), "{msg}");
    let gap = Alignment::new(vec![seg(Phone::Sil, 0.0, 0.1), seg(Phone::B, 0.2, 0.3)]);
    let err = generate(m, &gap, FPS, 8, Generator::Mlpg).unwrap_err();
    let msg = mouthpiece::error_chain(&err);
    assert!(msg.contains("segment 1"), "{msg}");
    let ok = Alignment::new(vec![seg(Phone::Sil, 0.0, 0.3)]);
    assert!(matches!(
        generate(m, &ok, f64::NAN, 8, Generator::Steps),
        Err(AnimateError::BadFps(_))
    ));
    let err = generate(m, &ok, 50.0, 8, Generator::Mlpg).unwrap_err();
    assert!(matches!(err, AnimateError::FpsMismatch { .. }), "{err}");
}

#[test]
fn generator_names_parse_and_print() {
    for g in [Generator::Mlpg, Generator::Steps, Generator::Spline] {
        assert_eq!(g.to_string().parse::<Generator>().unwrap(), g);
    }
    let err = "hmm".parse::<Generator>().unwrap_err();
    assert!(err.to_string().contains("mlpg, steps or spline"), "{err}");
}

#[test]
fn toy_talker_closes_its_lips_in_bilabials() {
    // The truth itself must close, or the closure test above would be meaningless.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let a = toy_talker::alignment_of(
        &[Phone::Sil, Phone::Aa, Phone::B, Phone::Aa, Phone::Sil],
        &mut rng,
    );
    let c = toy_talker::speak(&a, &mut rng);
    let frames = synthesis::bilabial_frames(&a, FPS, c.len());
    let min = frames[0]
        .iter()
        .map(|&k| inner_lip_aperture_px(&toy_talker::shape_of(&c[k])))
        .fold(f64::INFINITY, f64::min);
    assert!(min < 0.5, "{min}");
}

#[test]
fn the_closure_gain_keeps_short_bilabials_closed() {
    // Without the gain (pure ML), smoothing across a one-frame /p b m/ opens the lips more.
    let (corpus, _) = train_set();
    let ex: Vec<TrainExample> = corpus
        .iter()
        .map(|(a, c)| TrainExample::new(a, c))
        .collect();
    let ml_opts = PhoneModelOptions {
        closure_precision_gain: 1.0,
        ..PhoneModelOptions::default()
    };
    let ml = PhoneModels::train(&ex, FPS, &ml_opts).unwrap();
    let ml_rows = held_out_eval(&ml, false);
    let (with_gain, without) = (
        row("mlpg").bilabial_max_aperture_px,
        ml_rows[0].bilabial_max_aperture_px,
    );
    assert!(
        with_gain < without,
        "with gain {with_gain} px, without {without} px"
    );
    let bad = PhoneModelOptions {
        closure_precision_gain: 0.5,
        ..PhoneModelOptions::default()
    };
    assert!(matches!(
        PhoneModels::train(&ex, FPS, &bad),
        Err(AnimateError::BadOptions(_))
    ));
}

#[test]
fn a_short_phone_shows_its_middle_state_at_the_frame_nearest_its_centre() {
    // A 50 ms /b/ from 0.19 s: frames at 0.20 s (onset third by position) and none other.
    let a = Alignment::new(vec![
        seg(Phone::Sil, 0.0, 0.19),
        seg(Phone::B, 0.19, 0.24),
        seg(Phone::Aa, 0.24, 0.6),
    ]);
    let st = mouthpiece::animate::frame_states(&a, FPS, 15, 3);
    assert_eq!(st[5], (1, 1));
    // Long phones keep the proportional split: aa covers frames 6–14, thirds 6–8, 9–11, 12–14.
    assert_eq!(st[6], (2, 0));
    assert_eq!(st[10], (2, 1));
    assert_eq!(st[14], (2, 2));
}

/// The toy models trained with the toy face's apertures and its closure geometry, as `train`
/// does with an appearance model.
fn closure_set() -> &'static PhoneModels {
    static SET: OnceLock<PhoneModels> = OnceLock::new();
    SET.get_or_init(|| {
        let (corpus, _) = train_set();
        let apertures: Vec<Vec<f64>> = corpus
            .iter()
            .map(|(_, c)| {
                c.iter()
                    .map(|c| inner_lip_aperture_px(&toy_talker::shape_of(c)))
                    .collect()
            })
            .collect();
        let ex: Vec<TrainExample> = corpus
            .iter()
            .zip(&apertures)
            .map(|((a, c), ap)| TrainExample {
                aperture_px: Some(ap),
                ..TrainExample::new(a, c)
            })
            .collect();
        let mut m = PhoneModels::train(&ex, FPS, &PhoneModelOptions::default()).unwrap();
        let (gradient, gap0) = linear_gap(&toy_talker::shape_of, &[1.0; N_MODES]);
        m.set_closure_geometry(gradient, gap0).unwrap();
        m
    })
}

#[test]
fn the_closure_geometry_shuts_every_bilabial_and_keeps_mlpg_ahead() {
    let m = closure_set();
    let rows = held_out_eval(m, true);
    eprintln!("{rows:#?}");
    let (ml, st, sp) = (&rows[0], &rows[1], &rows[2]);
    assert!(
        ml.bilabial_max_aperture_px <= 0.05,
        "worst bilabial {} px",
        ml.bilabial_max_aperture_px
    );
    assert!(ml.bilabial_max_aperture_px <= row("mlpg").bilabial_max_aperture_px);
    for b in [st, sp] {
        assert!(ml.rmse_c < b.rmse_c, "{} vs {}", ml.rmse_c, b.rmse_c);
        assert!(ml.mouth_lmd_px < b.mouth_lmd_px);
        assert!(ml.aperture_corr > b.aperture_corr);
        assert!(ml.psnr_db > b.psnr_db);
        assert!(ml.bilabial_max_aperture_px <= b.bilabial_max_aperture_px);
    }
    // The closure targets were learnt from the apertures, and travel with the section.
    let summary = m.summary();
    assert!(summary.closure_tokens["b"] > 10, "{summary:?}");
    assert!(summary.closure_geometry);
    let bytes = m.write_section();
    assert_eq!(&PhoneModels::read_section(&bytes).unwrap(), m);
}

#[test]
fn the_closure_target_is_shut_and_holds_only_the_modes_that_move_the_lips() {
    let m = closure_set();
    let (gradient, gap0) = linear_gap(&toy_talker::shape_of, &[1.0; N_MODES]);
    // The toy's lips open along mode 0 alone (the others widen or move the mouth).
    assert!(gradient[0] > 1.0 && gradient[1..].iter().all(|g| g.abs() < 1e-9));
    for phone in [Phone::P, Phone::B, Phone::M] {
        let ctx = mouthpiece::animate::Context {
            left: Phone::Aa,
            centre: phone,
            right: Phone::Iy,
        };
        let g = m.gaussian(&ctx, m.states() / 2);
        let t = m.closure_target(phone, g).unwrap();
        let gap = gap0
            + gradient
                .iter()
                .zip(&t.mean)
                .map(|(a, v)| a * v)
                .sum::<f64>();
        assert!(gap <= 1e-9, "{phone}: gap {gap}");
        assert!((t.precision_gain[0] - 10_000.0).abs() < 1e-6);
        assert!(t.precision_gain[1..]
            .iter()
            .all(|&k| (k - 1.0).abs() < 1e-9));
    }
    assert!(m
        .closure_target(
            Phone::Aa,
            m.gaussian(
                &mouthpiece::animate::Context {
                    left: Phone::Sil,
                    centre: Phone::Aa,
                    right: Phone::Sil,
                },
                1
            )
        )
        .is_none());
}

#[test]
fn closure_geometry_of_the_wrong_length_is_refused() {
    let mut m = models().clone();
    assert!(matches!(
        m.set_closure_geometry(vec![1.0; N_MODES + 1], 0.0),
        Err(AnimateError::BadOptions(_))
    ));
    assert!(m
        .set_closure_geometry(vec![f64::NAN; N_MODES], 0.0)
        .is_err());
}

#[test]
fn a_version_1_section_still_loads() {
    // Version 1 had no variance prior after the closure gain, and ended after the Gaussians
    // (version 2 adds the closure targets and the geometry: here none, 4 + 1 bytes).
    let m = models();
    let v2 = m.write_section();
    let gain_end = 4 + 4 + 8 + 4 + 8 + 8 + 8 + 8;
    let mut v1 = v2[..gain_end].to_vec();
    v1.extend_from_slice(&v2[gain_end + 8..v2.len() - 5]);
    v1[..4].copy_from_slice(&1u32.to_le_bytes());
    let old = PhoneModels::read_section(&v1).unwrap();
    let a = toy_talker::corpus(1, 42).remove(0).0;
    let n = a.n_frames(FPS);
    assert_eq!(
        generate(&old, &a, FPS, n, Generator::Mlpg).unwrap(),
        generate(m, &a, FPS, n, Generator::Mlpg).unwrap()
    );
}

#[test]
fn flagged_frames_are_left_out_of_training() {
    // Wreck three frames of every sentence; flagged, they change nothing that matters.
    let (corpus, clean) = train_set();
    let wrecked: Vec<Vec<DVector<f64>>> = corpus
        .iter()
        .map(|(_, c)| {
            let mut c = c.clone();
            for v in c.iter_mut().skip(10).take(3) {
                v.fill(1e6);
            }
            c
        })
        .collect();
    let train = |flagged: &'static [usize]| {
        let ex: Vec<TrainExample> = corpus
            .iter()
            .zip(&wrecked)
            .map(|((a, _), c)| TrainExample {
                flagged_frames: flagged,
                ..TrainExample::new(a, c)
            })
            .collect();
        PhoneModels::train(&ex, FPS, &PhoneModelOptions::default()).unwrap()
    };
    static FLAGS: [usize; 3] = [10, 11, 12];
    let (with_flags, without) = (train(&FLAGS), train(&[]));
    let a = &toy_talker::corpus(1, 7)[0].0;
    let n = a.n_frames(FPS);
    let gen = |m: &PhoneModels| generate(m, a, FPS, n, Generator::Mlpg).unwrap();
    let worst = |x: &[DVector<f64>], y: &[DVector<f64>]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p - q).amax())
            .fold(0.0, f64::max)
    };
    let truth = gen(clean);
    assert!(
        worst(&gen(&with_flags), &truth) < 0.5,
        "flagged frames leaked in"
    );
    assert!(
        worst(&gen(&without), &truth) > 100.0,
        "the wrecked frames should matter"
    );
    // Unsorted flags are refused, not silently misread.
    let ex = [TrainExample {
        flagged_frames: &[5, 2],
        ..TrainExample::new(&corpus[0].0, &corpus[0].1)
    }];
    assert!(matches!(
        PhoneModels::train(&ex, FPS, &PhoneModelOptions::default()),
        Err(AnimateError::BadOptions(_))
    ));
}

/// Every frame of `a` from a stream fed one phone at a time, and for each frame how many
/// phones had been pushed when it came out (`a.segments.len() + 1` for frames after `finish`).
fn streamed(
    m: &PhoneModels,
    a: &Alignment,
    opts: StreamOptions,
) -> (Vec<DVector<f64>>, Vec<usize>) {
    let mut s = TrajectoryStream::new(m, FPS, opts).unwrap();
    let (mut out, mut when) = (Vec::new(), Vec::new());
    for (i, seg) in a.segments.iter().enumerate() {
        s.push(seg.phone, seg.duration_s()).unwrap();
        while let Some(c) = s.next_frame().unwrap() {
            out.push(c);
            when.push(i + 1);
        }
    }
    s.finish();
    while let Some(c) = s.next_frame().unwrap() {
        out.push(c);
        when.push(a.segments.len() + 1);
    }
    (out, when)
}

#[test]
fn a_stream_that_sees_the_whole_sentence_is_offline_mlpg() {
    // The closure set exercises the bilabial closure targets too.
    let m = closure_set();
    let everything = StreamOptions {
        lookahead_frames: 10_000,
        max_window_frames: 10_000,
        ..StreamOptions::default()
    };
    for (a, _) in toy_talker::corpus(5, 4242).iter() {
        let (c, when) = streamed(m, a, everything);
        assert!(when.iter().all(|&w| w == a.segments.len() + 1));
        let offline = generate(m, a, FPS, c.len(), Generator::Mlpg).unwrap();
        assert!(c.len() + 1 >= a.n_frames(FPS) && c.len() <= a.n_frames(FPS) + 1);
        for (k, (x, y)) in c.iter().zip(&offline).enumerate() {
            assert!(
                (x - y).amax() < 1e-6 * (1.0 + y.amax()),
                "frame {k}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn a_stream_emits_each_frame_once_the_input_reaches_its_look_ahead() {
    let m = models();
    let (a, _) = &toy_talker::corpus(1, 77)[0];
    for lookahead in [0usize, 1, 3] {
        let opts = StreamOptions {
            lookahead_frames: lookahead,
            ..StreamOptions::default()
        };
        let (c, when) = streamed(m, a, opts);
        let offline = generate(m, a, FPS, c.len(), Generator::Mlpg).unwrap();
        let mut frames_out_early = 0;
        for (k, &w) in when.iter().enumerate() {
            if w <= a.segments.len() {
                frames_out_early += 1;
                // Out only once the pushed phones reach past frame k + look-ahead ...
                let end = a.segments[w - 1].end_s;
                assert!(((k + lookahead) as f64) / FPS < end, "frame {k} early");
                // ... and as soon as they do: one phone fewer would not have reached.
                if w >= 2 {
                    let before = a.segments[w - 2].end_s;
                    let was_ready = ((k + lookahead) as f64) / FPS < before;
                    assert!(!was_ready, "frame {k} late");
                }
            }
        }
        // Most frames come out before the input ends: it streams.
        assert!(
            frames_out_early * 10 > c.len() * 8,
            "{frames_out_early}/{}",
            c.len()
        );
        // Close to offline MLPG (the toy's c spans about ±3).
        let rms = (c
            .iter()
            .zip(&offline)
            .map(|(x, y)| (x - y).norm_squared())
            .sum::<f64>()
            / (c.len() * N_MODES) as f64)
            .sqrt();
        assert!(rms < 0.5, "look-ahead {lookahead}: rms {rms} from offline");
        assert!(c.iter().all(|x| x.iter().all(|v| v.is_finite())));
    }
}

#[test]
fn a_stream_refuses_bad_input_with_clear_errors() {
    let m = models();
    let e = TrajectoryStream::new(m, 30.0, StreamOptions::default())
        .err()
        .unwrap();
    assert!(e.to_string().contains("trained at 25"), "{e}");
    let mut s = TrajectoryStream::new(m, FPS, StreamOptions::default()).unwrap();
    for d in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let e = s.push(Phone::Aa, d).unwrap_err().to_string();
        assert!(e.contains("expected a positive, finite duration"), "{e}");
    }
    assert_eq!(s.next_frame().unwrap(), None);
    s.push(Phone::Aa, 0.2).unwrap();
    s.finish();
    let e = s.push(Phone::B, 0.1).unwrap_err().to_string();
    assert!(e.contains("after the stream was finished"), "{e}");
    let n = std::iter::from_fn(|| s.next_frame().unwrap()).count();
    assert_eq!(n, 5);
    let bad = StreamOptions {
        lookahead_frames: 5,
        max_window_frames: 2,
        ..StreamOptions::default()
    };
    assert!(TrajectoryStream::new(m, FPS, bad).is_err());
}

#[test]
fn one_short_sentence_still_trains_phone_models_with_notes_on_what_backed_off() {
    let corpus = toy_talker::corpus(1, 31);
    let examples: Vec<TrainExample> = corpus
        .iter()
        .map(|(a, c)| TrainExample::new(a, c))
        .collect();
    let (m, notes) =
        PhoneModels::train_noting(&examples, FPS, &PhoneModelOptions::default()).unwrap();
    assert!(!notes.is_empty());
    assert!(
        notes
            .iter()
            .all(|n| n.contains("no speech phone has 10 training frames")
                || n.contains("no silence has 10 training frames")),
        "{notes:?}"
    );
    // More than one speech phone got a tree of its own in a thin state, so phones do not
    // all collapse onto one.
    assert!(m.summary().clusters > 2 * m.states(), "{:?}", m.summary());
    // Every phone generates.
    let mut t = 0.0;
    let segs: Vec<Segment> = Phone::ALL
        .iter()
        .map(|&p| {
            t += 0.1;
            seg(p, t - 0.1, t)
        })
        .collect();
    let a = Alignment::new(segs);
    let c = generate(&m, &a, FPS, a.n_frames(FPS), Generator::Mlpg).unwrap();
    assert!(c.iter().all(|x| x.iter().all(|v| v.is_finite())));
    // With a normal amount of data nothing is noted.
    let (_, none) = PhoneModels::train_noting(
        &train_set()
            .0
            .iter()
            .map(|(a, c)| TrainExample::new(a, c))
            .collect::<Vec<_>>(),
        FPS,
        &PhoneModelOptions::default(),
    )
    .unwrap();
    assert!(none.is_empty(), "{none:?}");
}

#[test]
fn too_few_frames_for_any_state_is_a_clear_error() {
    let a = Alignment::new(vec![seg(Phone::Sil, 0.0, 0.04), seg(Phone::Aa, 0.04, 0.16)]);
    let c: Vec<DVector<f64>> = (0..4)
        .map(|k| DVector::from_element(N_MODES, k as f64))
        .collect();
    let e = PhoneModels::train(
        &[TrainExample::new(&a, &c)],
        FPS,
        &PhoneModelOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, AnimateError::TooLittleData(_)), "{e:?}");
    assert!(e.to_string().contains("too little training data"), "{e}");
}
