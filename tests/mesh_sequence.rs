//! The channel's mesh level sequences: the corner sequence (default) is
//! refinement-consistent (every station of level l is a station of level
//! l + 1), power-law graded towards the tip and clamp, valid at every level
//! (reference and deflected), and its case field is validated; the uniform
//! (old) sequence stays selectable.

use velum::case::{Case, ChannelSection};
use velum::error::VelumError;
use velum::mesh::channel::{CantileverShape, ChannelMesh, ChannelMeshOpts, ChannelVariant, MeshSequence};
use velum::mesh::node_update::MovingMesh;
use velum::models::channel::mesh_opts;
use velum::models::fsi::Fsi;
use velum::system::System;

fn geom(variant: ChannelVariant) -> ChannelSection {
    let mut g = ChannelSection::default();
    if variant == ChannelVariant::Slit {
        g.thickness = 0.0;
    }
    g
}

fn case(file: &str, sets: &[&str]) -> velum::error::Result<Case> {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::load(std::path::Path::new(file), &s)
}

fn field_of(e: VelumError) -> String {
    match e {
        VelumError::Case { field, .. } => field,
        other => panic!("expected a case error, got {other}"),
    }
}

/// Every other station of `fine` is the station of `coarse` (bit for bit).
fn nested(coarse: &[f64], fine: &[f64]) -> bool {
    fine.len() == 2 * coarse.len() - 1 && coarse.iter().enumerate().all(|(i, &x)| fine[2 * i] == x)
}

#[test]
fn corner_levels_are_nested_and_monotone() {
    let o = ChannelMeshOpts::corner();
    assert_eq!(o.sequence, MeshSequence::Corner);
    assert_eq!(ChannelMeshOpts::default().sequence, MeshSequence::Uniform);
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        let g = geom(variant);
        let meshes: Vec<ChannelMesh> = (0..=4).map(|l| ChannelMesh::build(&g, variant, l, &o).unwrap()).collect();
        for m in &meshes {
            assert!(m.xs.windows(2).all(|w| w[1] > w[0]) && m.ys.windows(2).all(|w| w[1] > w[0]), "{variant:?} level {}", m.level);
        }
        for w in meshes.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            assert!(nested(&a.xs, &b.xs), "{variant:?}: x stations of level {} not in level {}", a.level, b.level);
            assert!(nested(&a.ys, &b.ys), "{variant:?}: y stations of level {} not in level {}", a.level, b.level);
            assert!(nested(&a.plate_xi_stations(), &b.plate_xi_stations()), "{variant:?}: structure stations");
            assert_eq!(4 * a.fluid.n_elems(), b.fluid.n_elems());
        }
        // power law at the tip: the element next to x_t shrinks by 2^3 per level
        // (plate and wake side), the one next to the clamp by 2^2
        let h_at = |m: &ChannelMesh, x: f64, side: i32| {
            let i = m.xs.iter().position(|&v| (v - x).abs() < 1e-12).unwrap();
            if side < 0 {
                m.xs[i] - m.xs[i - 1]
            } else {
                m.xs[i + 1] - m.xs[i]
            }
        };
        let (xc, xt) = (meshes[0].geom.x_clamp, meshes[0].geom.x_tip);
        for w in meshes[1..].windows(2) {
            for (x, side, ratio) in [(xt, -1, 8.0), (xt, 1, 8.0), (xc, 1, 4.0)] {
                let r = h_at(&w[0], x, side) / h_at(&w[1], x, side);
                assert!((r - ratio).abs() < 1e-9 * ratio, "{variant:?} level {}: ratio {r} at x = {x} (side {side})", w[0].level);
            }
        }
        // smallest element of level 4 stays above the Newton residual floor (~1e-6 H)
        let hmin = |s: &[f64]| s.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
        assert!(hmin(&meshes[4].xs) > 1e-6 && hmin(&meshes[4].ys) > 1e-6);
    }
}

#[test]
fn solid_and_beam_stations_carry_every_fluid_plate_node() {
    let g = geom(ChannelVariant::Thick);
    let m = ChannelMesh::build(&g, ChannelVariant::Thick, 2, &ChannelMeshOpts::corner()).unwrap();
    // fluid plate nodes: stations and midpoints; the solid (split [2, 1]) has them all as nodes
    let p = m.plate_x_stations();
    let s = m.solid_x_stations();
    assert_eq!(s.len(), 2 * p.len() - 1);
    for (i, w) in p.windows(2).enumerate() {
        assert_eq!(s[2 * i], w[0]);
        assert!((s[2 * i + 1] - 0.5 * (w[0] + w[1])).abs() < 1e-15);
    }
    assert_eq!(m.solid_y_stations(), m.plate_y_stations());
    // the FSI models build (every control point finds its structure node or element)
    for (file, v) in [("cases/fsi_solid2d.toml", "solid"), ("cases/fsi_beam1d.toml", "beam")] {
        for l in ["mesh.level=0", "mesh.level=1"] {
            let c = case(file, &[l]).unwrap();
            let f = Fsi::from_case(&c).unwrap();
            assert!(f.n_dofs() > 500, "{v} {l}");
        }
    }
    // the beam's stations are uniform in the corner sequence
    let sl = ChannelMesh::build(&geom(ChannelVariant::Slit), ChannelVariant::Slit, 1, &ChannelMeshOpts::corner()).unwrap();
    let xi = sl.plate_xi_stations();
    assert_eq!(xi.len(), 17);
    assert!(xi.windows(2).all(|w| (w[1] - w[0] - 0.1).abs() < 1e-14));
}

#[test]
fn corner_meshes_stay_valid_for_large_deflections() {
    let deg = std::f64::consts::PI / 180.0;
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        let g = geom(variant);
        for level in [0u32, 1, 2, 3, 4] {
            let mesh = ChannelMesh::build(&g, variant, level, &ChannelMeshOpts::corner()).unwrap();
            assert!(mesh.fluid.min_jacobian(&mesh.fluid.nodes).min_det > 0.0);
            for (d, th) in [(0.4, 30.0), (-0.4, -30.0), (0.3, 45.0), (0.2, 0.0), (0.0, 15.0)] {
                let sh = CantileverShape::new(g.splitter, g.y0, g.plate, d, th * deg).unwrap();
                let x = mesh.positions(&mesh.controls_for_centreline(|xi| sh.eval(xi)));
                let st = mesh.fluid.min_jacobian(&x);
                assert!(st.min_det > 0.0 && st.min_ratio > 0.05, "{variant:?} level {level}, d = {d}, theta = {th}: {st:?}");
            }
        }
    }
}

#[test]
fn sequence_field_is_validated_and_selects_the_options() {
    let f = "cases/fsi_solid2d.toml";
    assert_eq!(field_of(case(f, &["mesh.sequence=graded"]).unwrap_err()), "mesh.sequence");
    assert_eq!(field_of(case(f, &["mesh.sequence=uniform", "mesh.level=0"]).unwrap_err()), "mesh.level");
    assert_eq!(field_of(case(f, &["mesh.grading=3", "mesh.level=0"]).unwrap_err()), "mesh.level");
    assert_eq!(field_of(case(f, &["mesh.sequence=corner", "mesh.grading=3"]).unwrap_err()), "mesh.grading");
    assert_eq!(field_of(case(f, &["mesh.level=9"]).unwrap_err()), "mesh.level");
    assert_eq!(field_of(case("cases/invacuo_solid2d.toml", &["mesh.sequence=corner"]).unwrap_err()), "mesh.sequence");
    // default: corner; `mesh.grading` alone selects the old sequence with that ratio
    assert_eq!(mesh_opts(&case(f, &["mesh.level=0"]).unwrap()).sequence, MeshSequence::Corner);
    let u = mesh_opts(&case(f, &["mesh.grading=10"]).unwrap());
    assert!(u.sequence == MeshSequence::Uniform && u.grading_x == 10.0 && u.n_plate == 10);
    let u = mesh_opts(&case(f, &["mesh.sequence=uniform"]).unwrap());
    assert!(u.sequence == MeshSequence::Uniform && u.grading_x == 3.0 && u.solid_split == [1, 1]);
    // the old level-1 channel: 3,204 unknowns (README)
    let c = case(f, &["mesh.sequence=uniform", "mesh.level=1"]).unwrap();
    assert_eq!(Fsi::from_case(&c).unwrap().n_dofs(), 3204);
    // level 0 needs even level-1 counts
    let odd = ChannelMeshOpts { n_side: 5, ..ChannelMeshOpts::corner() };
    let e = ChannelMesh::build(&geom(ChannelVariant::Thick), ChannelVariant::Thick, 0, &odd).unwrap_err();
    assert_eq!(field_of(e), "mesh.level");
}
