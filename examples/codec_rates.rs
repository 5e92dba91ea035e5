//! Rate–quality table of every codec mode on synthetic speech-like tracks (t = 14, 25 Hz):
//! appearance bit/s, compression against 32-bit floats, pose bit/s, and the parameter error.
//!
//! `cargo run --release --example codec_rates [-- --json]`

use mouthpiece::codec::{self, synthetic, CodecContext, Mode};

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let t = 14;
    let fps = 25.0;
    let sd = synthetic::mode_sd(t);
    let ctx = CodecContext {
        mode_sd: &sd,
        fingerprint: 0x5EED,
        fps,
    };
    // Ten 20 s tracks (5,000 frames).
    let tracks: Vec<_> = (0..10)
        .map(|i| synthetic::track(&format!("s{i:02}"), 500, &sd, fps, 100 + i))
        .collect();
    let mut modes = vec![Mode::Float32, Mode::Paper1, Mode::Paper2];
    for kbps in [0.3, 0.6, 0.9, 1.2, 1.8, 2.4, 3.6] {
        modes.push(Mode::Rd { kbps });
    }
    let mut rows = Vec::new();
    for mode in &modes {
        let (mut app, mut pose, mut frames, mut abs_sd, mut wsq) = (0u64, 0u64, 0usize, 0.0, 0.0);
        for tr in &tracks {
            let enc = codec::encode(tr, &ctx, mode).expect("encode");
            let dec = codec::decode(&enc.bytes, &ctx).expect("decode");
            let e = codec::param_error(tr, &dec.params, &sd);
            app += enc.stats.appearance_bits;
            pose += enc.stats.pose_bits;
            frames += enc.stats.frames;
            abs_sd += e.mean_abs_sd * tr.frames.len() as f64;
            wsq += e.weighted_sq_err * tr.frames.len() as f64;
        }
        let dur = frames as f64 / fps;
        let wsq = wsq / frames as f64;
        rows.push(serde_json::json!({
            "mode": mode.to_string(),
            "bitrate_bps": app as f64 / dur,
            "compression_vs_float32": (frames * t * 32) as f64 / app as f64,
            "pose_bitrate_bps": pose as f64 / dur,
            "mean_abs_err_sd": abs_sd / frames as f64,
            "weighted_sq_err": wsq,
            "snr_db": -10.0 * wsq.max(1e-300).log10(),
        }));
    }
    if json {
        println!(
            "{}",
            serde_json::json!({ "t": t, "fps": fps, "frames": tracks.len() * 500, "rows": rows })
        );
    } else {
        println!(
            "{:<10} {:>10} {:>8} {:>9} {:>10} {:>12} {:>8}",
            "mode", "bit/s", "compr", "pose b/s", "err (sd)", "wsq err", "SNR dB"
        );
        for r in rows {
            println!(
                "{:<10} {:>10.1} {:>8.2} {:>9.1} {:>10.4} {:>12.3e} {:>8.2}",
                r["mode"].as_str().unwrap(),
                r["bitrate_bps"].as_f64().unwrap(),
                r["compression_vs_float32"].as_f64().unwrap(),
                r["pose_bitrate_bps"].as_f64().unwrap(),
                r["mean_abs_err_sd"].as_f64().unwrap(),
                r["weighted_sq_err"].as_f64().unwrap(),
                r["snr_db"].as_f64().unwrap()
            );
        }
    }
}
