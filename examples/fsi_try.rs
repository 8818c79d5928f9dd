use velum::case::Case;
use velum::models::fsi::Fsi;
use velum::solvers::System;
use velum::solvers::jacobian_check::check;
use velum::commands::check::wiggle;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let case = Case::load(std::path::Path::new(&args[0]), &args[1..]).unwrap();
    let mut m = Fsi::from_case(&case).unwrap();
    println!("{:?}", m.info());
    m.set_load_factor(0.7);
    let q0 = m.initial_state();
    let q: Vec<f64> = q0.iter().enumerate().map(|(i, v)| v + 0.01 * wiggle(i, 1)).collect();
    let qd: Vec<f64> = (0..q.len()).map(|i| 0.01 * wiggle(i, 2)).collect();
    let t = std::time::Instant::now();
    let r = check(&m as &dyn System, 0.0, &q, &qd, 1e-6, 400).unwrap();
    println!("check {:.1}s", t.elapsed().as_secs_f64());
    for b in &r.blocks { println!("{:>20} {:>20} K {:.2e} (scale {:.1e}) C {:.2e} (scale {:.1e})", b.rows, b.cols, b.jacobian_error, b.jacobian_scale, b.mass_error, b.mass_scale); }
}
