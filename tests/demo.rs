//! The README's first command, on a small built-in talker: every stage runs and writes its
//! outputs, and the figures it prints are sane.

#[test]
fn demo_trains_resynthesises_speaks_and_codes() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mp-demo");
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
        .args([
            "demo",
            "--sentences",
            "12",
            "--max-images",
            "400",
            "--format",
            "y4m",
            "--json",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["reconstruction_psnr_db"].as_f64().unwrap() > 24.0, "{v}");
    assert!(v["say_frames"].as_u64().unwrap() > 50);
    let rows = v["codec_rows"].as_array().unwrap();
    let row = |m: &str| {
        rows.iter()
            .find(|r| r["mode"] == m)
            .unwrap_or_else(|| panic!("no {m} row"))
    };
    assert!(
        row("paper1")["psnr_vs_uncoded_db"].as_f64() > row("paper2")["psnr_vs_uncoded_db"].as_f64()
    );
    assert!(row("phones")["bitrate_bps"].as_f64().unwrap() < 300.0);
    for f in [
        "model.mpce",
        "original.y4m",
        "reconstruction.y4m",
        "campfire.y4m",
        "campfire.wav",
        "campfire-sheet.png",
        "campfire.lab",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // The model, the file a user needs next, leads the list of what was written.
    let outputs = v["outputs"].as_array().unwrap();
    assert!(
        outputs[0].as_str().unwrap().ends_with("model.mpce"),
        "{outputs:?}"
    );
    let spoken = mouthpiece::media::read_video(&dir.join("campfire.y4m"), 25.0).unwrap();
    assert_eq!(
        spoken.frames.len() as u64,
        v["say_frames"].as_u64().unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
