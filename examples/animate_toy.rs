//! Trains phone models on the toy coarticulating talker (150 sentences), evaluates the three
//! generators on 20 held-out sentences — with the default models, with monophones (no context
//! splits) and without the closure gain — and prints one JSON object with the figures.
//!
//! `cargo run --release --example animate_toy`

#[path = "../tests/toy_talker/mod.rs"]
mod toy_talker;

use mouthpiece::animate::{PhoneModelOptions, PhoneModels, TrainExample};
use mouthpiece::eval::synthesis::{evaluate, EvalSentence};
use toy_talker::FPS;

fn main() -> anyhow::Result<()> {
    let train = toy_talker::corpus(150, 1);
    let test = toy_talker::corpus(20, 999);
    let examples: Vec<TrainExample> = train.iter().map(|(a, c)| TrainExample::new(a, c)).collect();
    let sentences: Vec<EvalSentence> = test
        .iter()
        .map(|(a, c)| EvalSentence {
            alignment: a,
            truth_c: c,
        })
        .collect();
    let variants = [
        ("default", PhoneModelOptions::default()),
        (
            "monophone",
            PhoneModelOptions {
                mdl_factor: 1e12,
                ..PhoneModelOptions::default()
            },
        ),
        (
            "no_closure_gain",
            PhoneModelOptions {
                closure_precision_gain: 1.0,
                ..PhoneModelOptions::default()
            },
        ),
    ];
    let mut out = serde_json::Map::new();
    for (name, opts) in variants {
        let t0 = std::time::Instant::now();
        let models = PhoneModels::train(&examples, FPS, &opts)?;
        let train_s = t0.elapsed().as_secs_f64();
        let rows = evaluate(
            &models,
            &sentences,
            FPS,
            &toy_talker::shape_of,
            Some(&toy_talker::render),
        );
        out.insert(
            name.to_string(),
            serde_json::json!({ "train_s": train_s, "summary": models.summary(), "rows": rows }),
        );
    }
    println!("{}", serde_json::Value::Object(out));
    Ok(())
}
