//! Times reading a reports file: `cargo run --release -p senloc-io --example read_reports FILE`.

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: read_reports FILE");
        std::process::exit(2);
    };
    let t = std::time::Instant::now();
    match senloc_io::read_reports_all(std::path::Path::new(&path)) {
        Ok((rows, bad)) => println!(
            "{} rows and {} bad in {:.3} s",
            rows.len(),
            bad.len(),
            t.elapsed().as_secs_f64()
        ),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
}
