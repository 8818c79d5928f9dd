//! The Turek-Hron level sequences (`mesh.sequence`): the corner sequence is
//! nested (every element vertex of level l is a node of level l + 1, in the
//! stations and in the fluid and flag meshes) and monotone (stations strictly
//! increasing), its smallest elements stay above the round-off floor, and
//! (ignored, heavier) the steady FSI1 / CFD1 / CSM1 convergence over the levels
//! with observed orders and Richardson limits.
//!
//!   cargo test --release --test turek_hron_levels
//!   cargo test --release --test turek_hron_levels corner_convergence -- --ignored --nocapture   (levels 2-4, a few minutes)

use velum::case::TurekHronTest;
use velum::mesh::channel::{MeshSequence, PowerEnd};
use velum::mesh::turek_hron::{TurekHronGeometry, TurekHronMesh, TurekHronMeshOpts, TurekHronStations};
use velum::models::turek_hron::*;
use velum::studies::turek_hron::{newton_settings, solve_cfd, solve_csm, solve_fsi};
use velum::system::System;

fn bench(t: TurekHronTest) -> TurekHronParams {
    TurekHronParams::benchmark(t).unwrap()
}

fn all_stations(s: &TurekHronStations) -> [(&'static str, &Vec<f64>); 10] {
    [
        ("x_root", &s.x_root),
        ("x_tip", &s.x_tip),
        ("y", &s.y),
        ("below", &s.below),
        ("above", &s.above),
        ("wake", &s.wake),
        ("outlet", &s.outlet),
        ("inlet", &s.inlet),
        ("top", &s.top),
        ("bottom", &s.bottom),
    ]
}

/// Element vertices (corner nodes) of nine-node elements.
fn vertices(elems: &[[usize; 9]], pos: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut seen = vec![false; pos.len()];
    let mut v = Vec::new();
    for e in elems {
        for a in [0, 2, 6, 8] {
            if !seen[e[a]] {
                seen[e[a]] = true;
                v.push(pos[e[a]]);
            }
        }
    }
    v
}

/// Whether every point of `coarse` is (to `tol`) a point of `fine` (grid hashing).
fn all_found(coarse: &[[f64; 2]], fine: &[[f64; 2]], tol: f64) -> Option<[f64; 2]> {
    let key = |p: [f64; 2]| ((p[0] / 1e-6).round() as i64, (p[1] / 1e-6).round() as i64);
    let mut map: std::collections::HashMap<(i64, i64), Vec<[f64; 2]>> = std::collections::HashMap::new();
    for &p in fine {
        map.entry(key(p)).or_default().push(p);
    }
    for &p in coarse {
        let (kx, ky) = key(p);
        let hit = (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                map.get(&(kx + dx, ky + dy)).is_some_and(|v| v.iter().any(|q| (q[0] - p[0]).abs() < tol && (q[1] - p[1]).abs() < tol))
            })
        });
        if !hit {
            return Some(p);
        }
    }
    None
}

#[test]
fn corner_sequence_is_nested_and_monotone() {
    let g = TurekHronGeometry::benchmark();
    let o = TurekHronMeshOpts::corner();
    assert_eq!(o.sequence, MeshSequence::Corner);
    let mut prev: Option<TurekHronStations> = None;
    let mut smallest = f64::INFINITY;
    for level in 1..=5 {
        let s = o.stations(&g, level).unwrap();
        for (name, st) in all_stations(&s) {
            assert!(st.windows(2).all(|w| w[1] > w[0]), "level {level} {name}: stations not increasing");
            smallest = smallest.min(st.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min));
        }
        if let Some(p) = &prev {
            for ((name, c), (_, f)) in all_stations(p).into_iter().zip(all_stations(&s)) {
                assert_eq!(f.len(), 2 * c.len() - 1, "level {level} {name}: not twice the elements");
                for (i, x) in c.iter().enumerate() {
                    // the same map at t = i/n and 2i/2n: equal up to the rounding of t
                    assert!(
                        (f[2 * i] - x).abs() < 1e-13 * (1.0 + x.abs()),
                        "level {level} {name}: station {i} ({x}) not nested ({})",
                        f[2 * i]
                    );
                }
            }
            // the element next to the tip shrinks by 2^p per level (power-law core)
            let (hc, hf) = (c_last(&p.x_tip), c_last(&s.x_tip));
            let p_tip = o.corner.tip.power;
            assert!(((hc / hf) - 2f64.powf(p_tip)).abs() < 1e-6 * 2f64.powf(p_tip), "tip element ratio {}", hc / hf);
        }
        prev = Some(s);
    }
    assert!(smallest > 1e-6, "smallest element at level 5: {smallest:e} D");
    // the meshes: every element vertex of level l is a node of level l + 1 (fluid and flag)
    let mut prev: Option<TurekHronMesh> = None;
    for level in 1..=3 {
        let m = TurekHronMesh::build(&g, level, &o).unwrap();
        if let Some(c) = &prev {
            let cv = vertices(&c.fluid.elems, &c.fluid.nodes);
            assert_eq!(all_found(&cv, &m.fluid.nodes, 1e-11), None, "fluid level {}: coarse vertex not a fine node", level - 1);
            let (cf, ff): (Vec<[f64; 2]>, Vec<[f64; 2]>) =
                ((0..c.flag.n_nodes()).map(|i| c.flag.coords(i)).collect(), (0..m.flag.n_nodes()).map(|i| m.flag.coords(i)).collect());
            let cfv = vertices(&c.flag.elements, &cf);
            assert_eq!(all_found(&cfv, &ff, 1e-11), None, "flag level {}: coarse vertex not a fine node", level - 1);
            assert_eq!(m.fluid.n_elems(), 4 * c.fluid.n_elems());
        }
        prev = Some(m);
    }
    // the old sequence is not nested (fixed ratios per element count), and stays the default of explicit options
    let u = TurekHronMeshOpts::default();
    assert_eq!(u.sequence, MeshSequence::Uniform);
    let (s1, s2) = (u.stations(&g, 1).unwrap(), u.stations(&g, 2).unwrap());
    assert!((s2.x_tip[2] - s1.x_tip[1]).abs() > 1e-3, "uniform sequence unexpectedly nested");
}

fn c_last(v: &[f64]) -> f64 {
    v[v.len() - 1] - v[v.len() - 2]
}

#[test]
fn sequence_is_a_case_field_and_the_uniform_one_keeps_the_old_mesh() {
    use velum::case::Case;
    let load = |sets: &[&str]| {
        let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
        Case::load(std::path::Path::new("cases/turek_hron_fsi1.toml"), &s).unwrap()
    };
    let c = load(&[]);
    assert_eq!(TurekHronSetup::from_case(&c).unwrap().mesh_opts.sequence, DEFAULT_SEQUENCE);
    let c = load(&["mesh.sequence=uniform", "mesh.level=2"]);
    let s = TurekHronSetup::from_case(&c).unwrap();
    assert_eq!(s.mesh_opts.sequence, MeshSequence::Uniform);
    let (a, b) = (TurekHronMesh::build(&s.geometry, 2, &s.mesh_opts).unwrap(), TurekHronMesh::benchmark(2).unwrap());
    assert_eq!(a.fluid.nodes, b.fluid.nodes);
    let c = load(&["mesh.sequence=corner"]);
    assert_eq!(TurekHronSetup::from_case(&c).unwrap().mesh_opts.sequence, MeshSequence::Corner);
    let e = Case::load(std::path::Path::new("cases/turek_hron_fsi1.toml"), &["mesh.sequence=graded".to_string()]).unwrap_err().to_string();
    assert!(e.contains("mesh.sequence"), "{e}");
}

// ---------------------------------------------------------------- heavier studies (ignored)

/// Options from the environment (exploration): VELUM_TH_SEQ (corner / uniform),
/// VELUM_TH_CORNER = "root_p,root_r,tip_p,tip_r,wake_p,wake_r,face_p,face_r,thk_p,thk_r",
/// VELUM_TH_COUNTS = "inlet,top,bottom,radial,flag,above,below,thickness,wake,outlet".
fn env_opts() -> TurekHronMeshOpts {
    let seq = std::env::var("VELUM_TH_SEQ").ok().and_then(|s| MeshSequence::parse(&s)).unwrap_or(MeshSequence::Corner);
    let mut o = TurekHronMeshOpts::for_sequence(seq);
    if let Ok(s) = std::env::var("VELUM_TH_CORNER") {
        let v: Vec<f64> = s.split(',').map(|x| x.parse().unwrap()).collect();
        let e = |k: usize| PowerEnd::new(v[2 * k], v[2 * k + 1]);
        o.corner.root = e(0);
        o.corner.tip = e(1);
        o.corner.wake = e(2);
        o.corner.face = e(3);
        o.corner.thickness = e(4);
    }
    if let Ok(s) = std::env::var("VELUM_TH_COUNTS") {
        let v: Vec<usize> = s.split(',').map(|x| x.parse().unwrap()).collect();
        o.n_inlet = v[0];
        o.n_top = v[1];
        o.n_bottom = v[2];
        o.n_radial = v[3];
        o.n_flag = v[4];
        o.n_above = v[5];
        o.n_below = v[6];
        o.n_thickness = v[7];
        o.n_wake = v[8];
        o.n_outlet = v[9];
    }
    o
}

/// Observed order and Richardson limit of three levels (h halving).
fn richardson(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let (d1, d2) = (b - a, c - b);
    if d1 == 0.0 || d2 == 0.0 || d1.signum() != d2.signum() {
        return None;
    }
    let p = (d1 / d2).abs().log2();
    Some((p, c + d2 / (2f64.powf(p) - 1.0)))
}

/// Steady FSI1 (VELUM_TH_TESTS = fsi (default), cfd, cfd2, csm or all) over VELUM_TH_LEVELS
/// (default "2,3,4") on the options of [`env_opts`] (default: the corner
/// sequence): values, differences, observed orders, Richardson limits and the
/// estimate |R_inf - R_finest| / |R_inf|.
#[test]
#[ignore]
fn corner_convergence() {
    let levels: Vec<u32> =
        std::env::var("VELUM_TH_LEVELS").unwrap_or_else(|_| "2,3,4".into()).split(',').map(|x| x.parse().unwrap()).collect();
    let o = env_opts();
    println!("options: {:?} {:?}", o.sequence, o.corner);
    let ns = newton_settings();
    let g = TurekHronGeometry::benchmark();
    let tests: Vec<TurekHronTest> = match std::env::var("VELUM_TH_TESTS").as_deref() {
        Ok("all") => vec![TurekHronTest::Fsi1, TurekHronTest::Cfd1, TurekHronTest::Csm1],
        Ok("csm") => vec![TurekHronTest::Csm1],
        Ok("cfd") => vec![TurekHronTest::Cfd1],
        Ok("cfd2") => vec![TurekHronTest::Cfd2],
        _ => vec![TurekHronTest::Fsi1],
    };
    for t in tests {
        let mut rows: Vec<(u32, usize, Vec<f64>, f64)> = Vec::new();
        for &l in &levels {
            let t0 = std::time::Instant::now();
            let (n, v) = match t {
                TurekHronTest::Fsi1 => {
                    let mut m = TurekHronFsi::new(bench(t), TurekHronMesh::build(&g, l, &o).unwrap()).unwrap();
                    let (q, _) = solve_fsi(&mut m, &ns).unwrap();
                    let (a, f) = (m.displacement_a(&q), m.steady_forces(&q));
                    (m.n_dofs(), vec![a[0], a[1], f[0], f[1]])
                }
                TurekHronTest::Cfd1 | TurekHronTest::Cfd2 => {
                    let mut m = TurekHronCfd::new(bench(t), TurekHronMesh::build(&g, l, &o).unwrap()).unwrap();
                    let (q, _) = solve_cfd(&mut m, &ns).unwrap();
                    let f = m.steady_forces(&q);
                    (m.n_dofs(), vec![f[0], f[1]])
                }
                _ => {
                    let mut m = TurekHronCsm::new(bench(t), g, l, &o).unwrap();
                    let (q, _) = solve_csm(&mut m, 4, &ns).unwrap();
                    let a = m.displacement_a(&q);
                    (m.n_dofs(), vec![a[0], a[1]])
                }
            };
            let s = t0.elapsed().as_secs_f64();
            println!("{t:?} L{l} n {n} values {:?} {s:.1} s", v.iter().map(|x| format!("{x:.8e}")).collect::<Vec<_>>());
            rows.push((l, n, v, s));
        }
        let names: &[&str] = match t {
            TurekHronTest::Fsi1 => &["ux(A)", "uy(A)", "drag", "lift"],
            TurekHronTest::Cfd1 | TurekHronTest::Cfd2 => &["drag", "lift"],
            _ => &["ux(A)", "uy(A)"],
        };
        let pubv = published_steady(t).unwrap();
        let published = |k: &str| match k {
            "ux(A)" => pubv.ux,
            "uy(A)" => pubv.uy,
            "drag" => pubv.drag,
            _ => pubv.lift,
        };
        for (k, name) in names.iter().enumerate() {
            let vals: Vec<f64> = rows.iter().map(|r| r.2[k]).collect();
            let mut line = format!("{t:?} {name}: {}", vals.iter().map(|x| format!("{x:.8e}")).collect::<Vec<_>>().join(" "));
            for w in vals.windows(3) {
                match richardson(w[0], w[1], w[2]) {
                    Some((p, lim)) => line += &format!(" | order {p:.2} limit {lim:.8e} est {:.2e}", ((lim - w[2]) / lim).abs()),
                    None => line += &format!(" | non-monotone (diffs {:.2e} {:.2e})", w[1] - w[0], w[2] - w[1]),
                }
            }
            if let Some(p) = published(name) {
                line += &format!(" | published {p:e} (finest {:+.3e})", vals[vals.len() - 1] / p - 1.0);
            }
            println!("{line}");
        }
    }
}
