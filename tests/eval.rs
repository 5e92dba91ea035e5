//! Degradations, the objective observer, plans, the results file, the server's API and the
//! analysis, on small synthetic videos.

mod eval_http;

use image::{Rgb, RgbImage};
use mouthpiece::eval::metrics::{mouth_rect, psnr_db, Rect};
use mouthpiece::eval::perceptual::analyse::{analyse_rows, write_report};
use mouthpiece::eval::perceptual::plan::{read_plan, unpack_sheet};
use mouthpiece::eval::perceptual::results::HEADER;
use mouthpiece::eval::{
    analyse, degrade, observer_level, observer_results, read_results, write_plan, write_results,
    Method, Metric, PerceptualServer, PlanVideo,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A 32-frame, 64×64 "face": a textured background and a dark "mouth" that opens and closes
/// smoothly (not periodically) while a bright dot moves across, so spatial and temporal
/// filters both change it.
fn video() -> Vec<RgbImage> {
    (0..32)
        .map(|k| {
            let t = k as f64;
            let open = 2.0 + 4.0 * (1.0 + (0.3 * t).sin()) + 2.0 * (0.13 * t + 1.0).sin();
            let dot_x = 8.0 + 1.5 * t;
            RgbImage::from_fn(64, 64, |x, y| {
                let (xf, yf) = (x as f64, y as f64);
                let mut v = [
                    (120 + ((x * 7 + y * 3) % 40)) as u8,
                    (90 + ((x ^ y) % 50)) as u8,
                    (80 + (y * 2 % 60)) as u8,
                ];
                if ((xf - 32.0) / 14.0).powi(2) + ((yf - 44.0) / open).powi(2) < 1.0 {
                    v = [60, 20, 30];
                }
                if (xf - dot_x).powi(2) + (yf - 16.0).powi(2) < 16.0 {
                    v = [250, 250, 240];
                }
                Rgb(v)
            })
        })
        .collect()
}

fn seq_psnr(a: &[RgbImage], b: &[RgbImage]) -> f64 {
    mouthpiece::eval::metrics::sequence_psnr_db(a, b, None)
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("mp-eval-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn level_fifteen_is_the_identity_for_every_method() {
    let v = video();
    for m in Method::ALL {
        assert_eq!(degrade(&v, m, 15.0, 3), v, "{m}");
    }
}

#[test]
fn every_method_degrades_monotonically_with_falling_level() {
    let v = video();
    for m in Method::ALL {
        let psnrs: Vec<f64> = [15.0, 12.0, 9.0, 6.0, 3.0, 0.0]
            .iter()
            .map(|&l| seq_psnr(&v, &degrade(&v, m, l, 3)))
            .collect();
        for w in psnrs.windows(2) {
            assert!(w[1] < w[0], "{m}: PSNR by level 15,12,9,6,3,0 = {psnrs:?}");
        }
        assert!(
            psnrs[5] < 30.0,
            "{m}: level 0 is barely degraded: {psnrs:?}"
        );
    }
}

#[test]
fn degradations_keep_size_and_frame_count_and_are_deterministic() {
    let v = video();
    for m in Method::ALL {
        let a = degrade(&v, m, 4.5, 11);
        assert_eq!(a.len(), v.len());
        assert!(a.iter().all(|f| f.dimensions() == (64, 64)));
        assert_eq!(a, degrade(&v, m, 4.5, 11), "{m} is not deterministic");
    }
    assert!(degrade(&[], Method::TemporalWarp, 0.0, 1).is_empty());
}

#[test]
fn observer_recovers_the_level_of_a_degraded_reference() {
    let v = video()[..16].to_vec();
    for m in Method::ALL {
        for target in [4.0, 10.0] {
            let test = degrade(&v, m, target, 5);
            let got = observer_level(&v, &test, m, Metric::Psnr, 5);
            assert!(
                (got - target).abs() < 1.0,
                "{m}: level {target} judged {got}"
            );
        }
    }
    let r = Rect {
        x0: 16,
        y0: 34,
        x1: 48,
        y1: 56,
    };
    let test = degrade(&v, Method::Morphological, 7.0, 5);
    let got = observer_level(&v, &test, Method::Morphological, Metric::MouthSsim(r), 5);
    assert!((got - 7.0).abs() < 1.0, "mouth SSIM judged {got}");
}

#[test]
fn observer_puts_the_reference_at_fifteen_and_noise_at_zero() {
    let v = video()[..8].to_vec();
    assert_eq!(
        observer_level(&v, &v, Method::GaussianBlur, Metric::Ssim, 1),
        15.0
    );
    let noise: Vec<RgbImage> = (0..v.len())
        .map(|k| {
            RgbImage::from_fn(64, 64, |x, y| {
                Rgb([((x * 97 + y * 31 + k as u32 * 13) % 256) as u8; 3])
            })
        })
        .collect();
    assert_eq!(
        observer_level(&v, &noise, Method::GaussianBlur, Metric::Psnr, 1),
        0.0
    );
}

#[test]
fn mouth_metric_uses_the_landmark_box() {
    let shape = mouthpiece::Shape {
        points: (0..68)
            .map(|i| nalgebra::Point2::new(20.0 + (i % 10) as f64, 40.0 + (i % 5) as f64))
            .collect(),
    };
    let r = mouth_rect(&shape, 0.1, 64, 64);
    assert!(r.x0 < 21 && r.x1 > 29 && r.y0 < 41 && r.y1 > 44, "{r:?}");
    let v = video();
    let d = Metric::MouthPsnr(r).distance(&v, &degrade(&v, Method::GaussianBlur, 0.0, 1));
    assert!(d < 0.0 && d > -100.0, "{d}");
}

#[test]
fn plan_sheets_unpack_to_the_videos_and_trials_repeat_each_model() {
    let dir = temp_dir("plan");
    let v = video();
    let tests = vec![
        PlanVideo {
            model: "t1".into(),
            frames: degrade(&v, Method::GaussianBlur, 2.0, 0),
        },
        PlanVideo {
            model: "t14".into(),
            frames: v[..20].to_vec(),
        },
    ];
    let levels: Vec<f64> = (0..=15).map(|l| l as f64).collect();
    let plan = write_plan(&dir, &v, 25.0, &tests, Method::TemporalWarp, &levels, 3, 42).unwrap();
    assert_eq!(read_plan(&dir.join("plan.json")).unwrap(), plan);
    assert_eq!(plan.levels.len(), 16);
    let sheet = image::open(dir.join(&plan.tests[1].sheet.file))
        .unwrap()
        .to_rgb8();
    assert_eq!(
        unpack_sheet(&sheet, 64, 64, plan.columns, 20),
        tests[1].frames
    );
    let l3 = &plan.levels[3];
    let sheet = image::open(dir.join(&l3.sheet.file)).unwrap().to_rgb8();
    assert_eq!(
        unpack_sheet(&sheet, 64, 64, plan.columns, v.len()),
        degrade(&v, Method::TemporalWarp, l3.level, 42)
    );
    let trials = plan.trials_for("ann");
    assert_eq!(trials.len(), 6);
    for m in ["t1", "t14"] {
        assert_eq!(trials.iter().filter(|t| t.model == m).count(), 3);
    }
    assert_eq!(trials, plan.trials_for("ann"));
    assert!(trials
        .iter()
        .enumerate()
        .all(|(i, t)| t.trial == i && t.start_index < 16));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plan_rejects_a_frame_of_the_wrong_size_naming_it() {
    let dir = temp_dir("plan-bad");
    let v = video();
    let mut frames = v.clone();
    frames[5] = RgbImage::new(32, 32);
    let tests = vec![PlanVideo {
        model: "t2".into(),
        frames,
    }];
    let e = write_plan(
        &dir,
        &v,
        25.0,
        &tests,
        Method::GaussianBlur,
        &[0.0, 15.0],
        1,
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("frame 5") && e.contains("t2"), "{e}");
    assert!(!dir.join("plan.json").exists());
    let dup = vec![
        PlanVideo {
            model: "a".into(),
            frames: v.clone(),
        },
        PlanVideo {
            model: "a".into(),
            frames: v.clone(),
        },
    ];
    assert!(write_plan(&dir, &v, 25.0, &dup, Method::GaussianBlur, &[0.0], 1, 0).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn analyse_gives_the_hand_calculated_means_and_standard_errors() {
    let dir = temp_dir("analyse");
    let a = dir.join("ann.csv");
    let b = dir.join("bob.csv");
    std::fs::write(
        &a,
        format!("{HEADER}\nann,0,t1,2,0,0\nann,1,t14,10,0,0\nann,2,t1,4,0,0\n"),
    )
    .unwrap();
    std::fs::write(&b, format!("{HEADER}\nbob,0,t1,9,0,0\nbob,1,t14,12,0,0\n")).unwrap();
    let an = analyse(&[a, b]).unwrap();
    assert_eq!(an.n_matches, 5);
    let (t1, t14) = (&an.models[0], &an.models[1]);
    assert_eq!((t1.model.as_str(), t1.n, t1.viewers), ("t1", 3, 2));
    // t1: 2, 4, 9 → mean 5; squared deviations 9 + 1 + 16 = 26; sd = √(26/2) = √13.
    assert!((t1.mean_level - 5.0).abs() < 1e-12);
    assert!((t1.sd_level - 13f64.sqrt()).abs() < 1e-12);
    assert!((t1.se_level - (13.0f64 / 3.0).sqrt()).abs() < 1e-12);
    // t14: 10, 12 → mean 11; sd = √2; se = √2/√2 = 1.
    assert_eq!((t14.model.as_str(), t14.n), ("t14", 2));
    assert!((t14.mean_level - 11.0).abs() < 1e-12);
    assert!((t14.se_level - 1.0).abs() < 1e-12);
    let written = write_report(&dir.join("report"), &an).unwrap();
    assert_eq!(written.len(), 3);
    let png = image::open(dir.join("report/quality.png"))
        .unwrap()
        .to_rgb8();
    assert!(png.pixels().any(|p| p.0 != [255, 255, 255]));
    let svg = std::fs::read_to_string(dir.join("report/quality.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("equivalent level"));
    let csv = std::fs::read_to_string(dir.join("report/summary.csv")).unwrap();
    assert!(csv.contains("t1,3,2,5.0000,3.6056,2.0817"), "{csv}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn observer_results_go_through_the_same_file_and_analysis() {
    let dir = temp_dir("observer");
    let v = video();
    let tests = vec![
        PlanVideo {
            model: "t2".into(),
            frames: degrade(&v, Method::GaussianBlur, 3.0, 0),
        },
        PlanVideo {
            model: "t6".into(),
            frames: degrade(&v, Method::GaussianBlur, 11.0, 0),
        },
    ];
    let rows = observer_results(
        &v,
        &tests,
        Method::GaussianBlur,
        Metric::Psnr,
        0,
        "observer-psnr",
    );
    let path = dir.join("observer.csv");
    write_results(&path, &rows).unwrap();
    assert_eq!(read_results(&path).unwrap(), rows);
    let an = analyse_rows(vec![path], &rows);
    assert!(an.models[0].mean_level < an.models[1].mean_level, "{an:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_results_files_are_reported_with_their_line() {
    let dir = temp_dir("bad-results");
    let p = dir.join("r.csv");
    std::fs::write(&p, "who,what\n").unwrap();
    assert!(analyse(std::slice::from_ref(&p))
        .unwrap_err()
        .to_string()
        .contains("line 1"));
    std::fs::write(&p, format!("{HEADER}\nann,0,t1,3,0\n")).unwrap();
    let e = analyse(std::slice::from_ref(&p)).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("r.csv"), "{e}");
    std::fs::write(&p, format!("{HEADER}\n")).unwrap();
    assert!(analyse(&[p]).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn server_records_matches_and_refuses_bad_ones() {
    let dir = temp_dir("server");
    let v = video();
    let tests = vec![PlanVideo {
        model: "t3".into(),
        frames: v.clone(),
    }];
    let plan = write_plan(
        &dir,
        &v,
        25.0,
        &tests,
        Method::GaussianBlur,
        &[0.0, 7.5, 15.0],
        2,
        9,
    )
    .unwrap();
    let results = dir.join("results.csv");
    let server = PerceptualServer::bind(&dir.join("plan.json"), 0, &results).unwrap();
    let port = server.port();
    let server_token = server.token().to_string();
    let stop = Arc::new(AtomicBool::new(false));
    let handle = {
        let stop = stop.clone();
        std::thread::spawn(move || server.run(Some(stop)))
    };
    let (code, page) = eval_http::request(port, "GET", "/", None);
    assert_eq!(code, 200);
    assert!(page.contains("id=\"slider\"") && page.contains("id=\"match\""));
    let (code, body) = eval_http::request(port, "GET", "/api/trials?viewer=ann", None);
    assert_eq!(code, 200);
    let session: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(session["trials"].as_array().unwrap().len(), 2);
    let (code, png) = eval_http::request_bytes(
        port,
        "GET",
        &format!("/sheets/{}", plan.levels[1].sheet.file),
        None,
    );
    assert_eq!(code, 200);
    assert!(image::load_from_memory(&png).is_ok());
    assert_eq!(
        eval_http::request(port, "GET", "/sheets/../plan.json", None).0,
        404
    );
    let good = r#"{"viewer":"ann","trial":0,"model":"t3","level":7.5,"response_s":4.0}"#;
    let token = server_token.as_str();
    // The page carries the session token; a match without it, with a wrong one, from another
    // page or to another host name is refused and not written.
    assert!(
        page.contains(token),
        "the page does not carry the session token"
    );
    assert_eq!(
        eval_http::request(port, "POST", "/api/match", Some(good)).0,
        403
    );
    assert_eq!(
        eval_http::request_token(port, "POST", "/api/match", "0123", Some(good)).0,
        403
    );
    let host = format!("127.0.0.1:{port}");
    let forged = eval_http::request_with(
        port,
        "POST",
        "/api/match",
        &[
            ("Host", &host),
            ("Origin", "http://evil.example"),
            ("X-Mouthpiece-Token", token),
        ],
        Some(good),
    );
    assert_eq!(forged.0, 403);
    let rebound = eval_http::request_with(
        port,
        "GET",
        "/plan.json",
        &[("Host", &format!("evil.example:{port}"))],
        None,
    );
    assert_eq!(rebound.0, 403);
    assert!(!results.exists(), "a refused match was written");
    let own_origin = format!("http://localhost:{port}");
    let (code, _) = eval_http::request_with(
        port,
        "GET",
        "/plan.json",
        &[
            ("Host", &format!("localhost:{port}")),
            ("Origin", &own_origin),
        ],
        None,
    );
    assert_eq!(code, 200);
    // A client that stalls mid-body holds up no one else.
    let mut stalled = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    {
        use std::io::Write;
        write!(
            stalled,
            "POST /api/match HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Mouthpiece-Token: {token}\r\nContent-Length: 5000\r\n\r\n{{"
        )
        .unwrap();
        stalled.flush().unwrap();
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let t0 = std::time::Instant::now();
    assert_eq!(
        eval_http::request_token(port, "POST", "/api/match", token, Some(good)).0,
        200
    );
    assert!(
        t0.elapsed().as_secs_f64() < 5.0,
        "blocked behind the stalled client"
    );
    drop(stalled);
    // The row is on disk as soon as the answer comes back.
    let rows = read_results(&results).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(
        (
            rows[0].viewer.as_str(),
            rows[0].trial,
            rows[0].model.as_str(),
            rows[0].level
        ),
        ("ann", 0, "t3", 7.5)
    );
    assert!(rows[0].unix_time_s > 1.0e9 && rows[0].response_s == 4.0);
    assert_eq!(
        eval_http::request_token(port, "POST", "/api/match", token, Some(good)).0,
        409
    );
    let off_scale = r#"{"viewer":"ann","trial":1,"model":"t3","level":7.0,"response_s":1.0}"#;
    assert_eq!(
        eval_http::request_token(port, "POST", "/api/match", token, Some(off_scale)).0,
        400
    );
    assert_eq!(
        eval_http::request_token(port, "POST", "/api/match", token, Some("nonsense")).0,
        400
    );
    assert_eq!(
        eval_http::request(port, "GET", "/api/trials?viewer=a,b", None).0,
        400
    );
    stop.store(true, Ordering::SeqCst);
    handle.join().unwrap().unwrap();
    // Power lost mid-append: a torn last line. The restarted server drops it, says so, and
    // knows what is done, so the viewer resumes.
    {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&results)
            .unwrap();
        f.write_all(b"ann,1,t3,7.").unwrap();
    }
    let server = PerceptualServer::bind(&dir.join("plan.json"), 0, &results).unwrap();
    assert_eq!(server.warnings().len(), 1);
    assert!(
        server.warnings()[0].contains("line 3"),
        "{:?}",
        server.warnings()
    );
    assert_eq!(read_results(&results).unwrap().len(), 1);
    let port = server.port();
    let stop = Arc::new(AtomicBool::new(false));
    let handle = {
        let stop = stop.clone();
        std::thread::spawn(move || server.run(Some(stop)))
    };
    let (_, body) = eval_http::request(port, "GET", "/api/trials?viewer=ann", None);
    let session: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(session["done"], serde_json::json!([0]));
    stop.store(true, Ordering::SeqCst);
    handle.join().unwrap().unwrap();
    let _ = psnr_db;
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn consistency_is_reported_for_every_method_and_metric() {
    let a = video()[..8].to_vec();
    let b: Vec<RgbImage> = a.iter().map(image::imageops::flip_horizontal).collect();
    let mouth = Rect {
        x0: 16,
        y0: 34,
        x1: 48,
        y1: 56,
    };
    let sentence = |v: &Vec<RgbImage>| mouthpiece::eval::ObserverSentence {
        reference: v.clone(),
        tests: vec![
            PlanVideo {
                model: "t1".into(),
                frames: degrade(v, Method::GaussianBlur, 5.0, 0),
            },
            PlanVideo {
                model: "t2".into(),
                frames: degrade(v, Method::GaussianBlur, 12.0, 0),
            },
        ],
        mouth,
    };
    let sentences = [sentence(&a), sentence(&b)];
    let c = mouthpiece::eval::observer_consistency(
        &sentences,
        &[Method::GaussianBlur, Method::TemporalWarp],
        &[Metric::Psnr, Metric::MouthPsnr(Rect::full(1, 1))],
        0,
    );
    assert_eq!(c.len(), 4);
    let blur_psnr = &c[0];
    assert_eq!(
        (blur_psnr.method.as_str(), blur_psnr.metric.as_str()),
        ("blur", "psnr")
    );
    assert!(blur_psnr.mean_sd_level < 0.5, "{blur_psnr:?}");
    assert!(
        (blur_psnr.mean_level_by_model[0].1 - 5.0).abs() < 1.0,
        "{blur_psnr:?}"
    );
}

#[test]
fn analyse_command_prints_one_json_object_and_writes_the_report() {
    let dir = temp_dir("cli-analyse");
    let r = dir.join("r.csv");
    std::fs::write(
        &r,
        format!("{HEADER}\nann,0,t1,2,0,0\nann,1,t1,4,0,0\nann,2,t6,9,0,0\n"),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(["perceptual", "analyse"])
        .arg(&r)
        .arg("-o")
        .arg(dir.join("report"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["models"][0]["model"], "t1");
    assert_eq!(v["models"][0]["mean_level"], 3.0);
    assert!(dir.join("report/quality.svg").is_file() && dir.join("report/quality.png").is_file());
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args(["perceptual", "analyse", "/nonexistent/r.csv", "-o"])
        .arg(dir.join("report2"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/nonexistent/r.csv"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn compare_with_landmarks_measures_the_face_apart_from_the_background() {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval-compare-face");
    let _ = std::fs::remove_dir_all(&d);
    let pts = d.join("pts");
    std::fs::create_dir_all(&pts).unwrap();
    let a = video();
    // The second video differs only right of x = 48, outside the "face" below.
    let b: Vec<RgbImage> = a
        .iter()
        .map(|f| {
            let mut g = f.clone();
            for y in 0..64 {
                for x in 48..64 {
                    g.get_pixel_mut(x, y).0 = [0, 0, 0];
                }
            }
            g
        })
        .collect();
    let (pa, pb) = (d.join("a.y4m"), d.join("b.y4m"));
    mouthpiece::media::write_video(&pa, &a, 25.0, None).unwrap();
    mouthpiece::media::write_video(&pb, &b, 25.0, None).unwrap();
    // 68 landmarks on a circle of radius 12 around (24, 32).
    let shape = mouthpiece::Shape {
        points: (0..68)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / 68.0;
                nalgebra::Point2::new(24.0 + 12.0 * t.cos(), 32.0 + 12.0 * t.sin())
            })
            .collect(),
    };
    for k in 0..a.len() {
        std::fs::write(
            pts.join(format!("{k:06}.pts")),
            mouthpiece::geometry::pts::to_pts_string(&shape),
        )
        .unwrap();
    }
    let run = |extra: &[&str]| {
        let mut args = vec![
            "compare",
            pa.to_str().unwrap(),
            pb.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
            .args(&args)
            .output()
            .unwrap()
    };
    let o = run(&["--landmarks", pts.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["psnr_db"].as_f64().unwrap() < 30.0, "{v}");
    assert_eq!(v["face_psnr_db"].as_f64().unwrap(), 100.0, "{v}");
    assert!((v["face_ssim"].as_f64().unwrap() - 1.0).abs() < 1e-9, "{v}");
    // Without --landmarks, no face figures; with the wrong count, an error naming the folder.
    let o = run(&[]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("face_psnr_db").is_none(), "{v}");
    std::fs::remove_file(pts.join("000000.pts")).unwrap();
    let o = run(&["--landmarks", pts.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("pts") && e.contains("expected one a frame"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
