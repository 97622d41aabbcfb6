//! `cargo bench --bench rays`: the same measurement as `embrace bench` with its defaults (raw ray
//! rates per backend and thread count, the integrator's fraction of them, build time, memory).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cfg = embrace::bench::BenchConfig {
        scenes: embrace::bench::default_scenes(&std::env::temp_dir(), 1_000_000)?,
        env: embrace::bench::default_env(),
        side: 512,
        repeats: 5,
        image: 256,
        spp: 4,
    };
    print!("{}", embrace::bench::table(&embrace::bench::run(&cfg)?));
    Ok(())
}
