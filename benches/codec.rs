//! Encode and decode speed of 10,000 frames (t = 14) in each mode.

use criterion::{criterion_group, criterion_main, Criterion};
use mouthpiece::codec::{self, synthetic, CodecContext, Mode};

fn bench(c: &mut Criterion) {
    let sd = synthetic::mode_sd(14);
    let ctx = CodecContext {
        mode_sd: &sd,
        fingerprint: 1,
        fps: 25.0,
    };
    let track = synthetic::track("bench", 10_000, &sd, 25.0, 1);
    for mode in [Mode::Paper1, Mode::Paper2, Mode::Rd { kbps: 1.8 }] {
        let bytes = codec::encode(&track, &ctx, &mode).unwrap().bytes;
        c.bench_function(&format!("encode_10k_frames_{}", mode.name()), |b| {
            b.iter(|| codec::encode(&track, &ctx, &mode).unwrap())
        });
        c.bench_function(&format!("decode_10k_frames_{}", mode.name()), |b| {
            b.iter(|| codec::decode(&bytes, &ctx).unwrap())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
