//! `cargo run --release --example bench_bundle -- PARTICLES STEPS THREADS`: prints the report as JSON.
fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let r = fibermech::bridge::bench::particle::bench_bundle(a[0], a[1], a[2]);
    println!("{}", serde_json::to_string(&r).unwrap());
}
