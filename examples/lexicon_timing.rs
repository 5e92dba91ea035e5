//! Prints how long loading the whole CMU dictionary takes (a quick check beside the bench).
use mouthpiece::phonetics::Lexicon;
fn main() {
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let lex = Lexicon::builtin();
        let parsed = t.elapsed();
        drop(lex);
        println!(
            "parse {:.1} ms, with drop {:.1} ms",
            parsed.as_secs_f64() * 1e3,
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}
