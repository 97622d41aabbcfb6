//! `cargo bench --bench rays`: the same measurement as `embrace bench` with its defaults (raw ray
//! rates per backend and thread count, the integrator's fraction of them, build time, memory).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenes = embrace::bench::default_scenes(&std::env::temp_dir(), 1_000_000)?;
    let cfg = embrace::bench::BenchConfig::new(scenes, embrace::bench::default_env());
    print!("{}", embrace::bench::table(&embrace::bench::run(&cfg)?));
    Ok(())
}
