//! Moving mesh: node-update validity, geometric conservation, ALE exactness,
//! and the assembled Jacobian with shape derivatives against finite differences.

use velum::assembly::{DofMapBuilder, Offsets};
use velum::case::{ChannelSection, TimeScheme};
use velum::mesh::channel::{Boundary, CantileverShape, ChannelMesh, ChannelMeshOpts, ChannelVariant, BOUNDARIES};
use velum::mesh::node_update::MovingMesh;
use velum::mesh::rect::RectMesh;
use velum::models::channel::*;
use velum::physics::fluid::FluidKernel;
use velum::solvers::jacobian_check::check;
use velum::solvers::newton::NewtonSettings;
use velum::solvers::time::Stepper;

fn geom(variant: ChannelVariant) -> ChannelSection {
    let mut g = ChannelSection::default();
    if variant == ChannelVariant::Slit {
        g.thickness = 0.0;
    }
    g
}

#[test]
fn node_update_keeps_elements_valid_for_large_deflections() {
    let deg = std::f64::consts::PI / 180.0;
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        for level in [1u32, 2, 3] {
            let g = geom(variant);
            let mesh = ChannelMesh::build(&g, variant, level, &ChannelMeshOpts::default()).unwrap();
            let mut worst = f64::INFINITY;
            let mut worst_case = (0.0, 0.0);
            let (mut tested, mut skipped) = (0, 0);
            for id in -4..=4 {
                for it in -3..=3 {
                    let (d, th) = (0.1 * id as f64, 15.0 * it as f64);
                    let sh = CantileverShape::new(g.splitter, g.y0, g.plate, d, th * deg).unwrap();
                    // the tip really has the requested deflection and rotation
                    let (tip, tan) = sh.eval(g.plate);
                    assert!((tip[1] - g.y0 - d).abs() < 1e-12 && (tan[1].atan2(tan[0]) - th * deg).abs() < 1e-12);
                    // S-shapes whose bulge exceeds the tip deflection bound would leave
                    // less than 0.1 H to the wall: outside the admissible range
                    let wmax = (0..=160).map(|i| (sh.eval(g.plate * i as f64 / 160.0).0[1] - g.y0).abs()).fold(0.0f64, f64::max);
                    if wmax > 0.4 + 1e-9 {
                        assert!(d * th < 0.0, "a cantilever-like shape was skipped");
                        skipped += 1;
                        continue;
                    }
                    tested += 1;
                    let p = mesh.controls_for_centreline(|xi| sh.eval(xi));
                    let x = mesh.positions(&p);
                    let st = mesh.fluid.min_jacobian(&x);
                    assert!(
                        st.min_det > 0.0,
                        "{variant:?} level {level}: d = {d}, theta = {th}: min det J = {:.3e} in element {}",
                        st.min_det,
                        st.element
                    );
                    if st.min_ratio < worst {
                        worst = st.min_ratio;
                        worst_case = (d, th);
                    }
                }
            }
            assert!(tested >= 50, "{tested}");
            println!("{variant:?} level {level}: {tested} shapes ({skipped} S-shapes with |w| > 0.4 skipped)");
            println!(
                "{variant:?} level {level}: {} elements, min det(J)/det(J_ref) over the sweep = {worst:.3} (at d = {}, theta = {})",
                mesh.fluid.n_elems(),
                worst_case.0,
                worst_case.1
            );
            assert!(worst > 0.05);
        }
    }
}

#[test]
fn node_update_weights_are_consistent() {
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        let mesh = ChannelMesh::build(&geom(variant), variant, 1, &ChannelMeshOpts::default()).unwrap();
        let g = mesh.geom;
        for n in 0..mesh.fluid.n_nodes() {
            let (w, _) = mesh.update_weights(n);
            let x = mesh.fluid.nodes[n];
            let moving = x[0] >= g.x_clamp - 1e-12 && x[0] < g.x_wake - 1e-12;
            // rigid regions carry no weights, the moving block does (except the wall rows)
            let on_wall = x[1] == 0.0 || x[1] == g.height;
            assert_eq!(!w.is_empty(), moving && !on_wall, "node {n} at {x:?}");
            // weights in [0, 1], summing to at most 1
            let s: f64 = w.iter().map(|p| p.1).sum();
            assert!(w.iter().all(|p| p.1 > 0.0 && p.1 <= 1.0 + 1e-14) && s <= 1.0 + 1e-12);
        }
        // plate nodes sit on control points whose reference is the node position
        for b in [Boundary::PlateUpper, Boundary::PlateLower, Boundary::PlateTip] {
            for &n in mesh.boundary(b) {
                let c = mesh.node_control(n).expect("plate node without control point");
                assert_eq!(mesh.control_points()[c].reference, mesh.fluid.nodes[n]);
            }
        }
        // stations: fluid nodes on the plate at stations and midpoints
        let st = mesh.plate_x_stations();
        let n_expected = 2 * (st.len() - 1) + 1;
        assert_eq!(mesh.boundary(Boundary::PlateUpper).len(), n_expected);
        for b in BOUNDARIES {
            assert!(!mesh.boundary(b).is_empty(), "{b:?} empty");
        }
    }
}

#[test]
fn explicit_stations_are_honoured() {
    let g = geom(ChannelVariant::Thick);
    let xs = vec![1.2, 1.3, 1.5, 1.9, 2.4, 2.7, 2.8];
    let ys = vec![0.475, 0.49, 0.51, 0.525];
    let opts = ChannelMeshOpts { plate_x_stations: Some(xs.clone()), plate_y_stations: Some(ys.clone()), ..Default::default() };
    let mesh = ChannelMesh::build(&g, ChannelVariant::Thick, 2, &opts).unwrap();
    assert_eq!(mesh.plate_x_stations(), &xs[..]);
    assert_eq!(mesh.plate_y_stations(), &ys[..]);
    // the tip face nodes are the y stations and their midpoints
    let mut tip: Vec<f64> = mesh.boundary(Boundary::PlateTip).iter().map(|&n| mesh.fluid.nodes[n][1]).collect();
    tip.sort_by(|a, b| a.total_cmp(b));
    assert_eq!(tip.len(), 7);
    assert!((tip[1] - 0.4825).abs() < 1e-14 && (tip[6] - 0.525).abs() < 1e-14);
    // bad stations are rejected with the field named
    let bad = ChannelMeshOpts { plate_x_stations: Some(vec![1.2, 2.0, 1.9, 2.8]), ..Default::default() };
    let e = ChannelMesh::build(&g, ChannelVariant::Thick, 1, &bad).unwrap_err();
    assert!(e.to_string().contains("plate_x_stations"), "{e}");
}

/// Prescribed transverse plate motion: each control point moves by
/// (0, a(t) (xi/l)^2), a(t) = amp sin(omega t), or amp (1 - cos(omega t))/2
/// when `from_rest` (position and velocity zero at t = 0).
fn transverse_motion(mesh: &ChannelMesh, amp: f64, omega: f64, from_rest: bool) -> impl Fn(f64) -> [Vec<[f64; 2]>; 3] + Send + Sync {
    let refs: Vec<([f64; 2], f64)> = mesh.control_points().iter().map(|c| (c.reference, (c.lagrangian[0] / 1.6).powi(2))).collect();
    move |t: f64| {
        let (s, c) = ((omega * t).sin(), (omega * t).cos());
        let (a, ad, add) = if from_rest {
            (0.5 * amp * (1.0 - c), 0.5 * amp * omega * s, 0.5 * amp * omega * omega * c)
        } else {
            (amp * s, amp * omega * c, -amp * omega * omega * s)
        };
        [
            refs.iter().map(|(r, s)| [r[0], r[1] + a * s]).collect(),
            refs.iter().map(|(_, s)| [0.0, ad * s]).collect(),
            refs.iter().map(|(_, s)| [0.0, add * s]).collect(),
        ]
    }
}

#[test]
fn geometric_conservation_uniform_flow_on_moving_channel_mesh() {
    for scheme in [TimeScheme::Bdf2, TimeScheme::Midpoint] {
        for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
            let mesh = ChannelMesh::build(&geom(variant), variant, 1, &ChannelMeshOpts::default()).unwrap();
            let nc = mesh.control_points().len();
            let lay = FluidLayout::new(0, &mesh.fluid, nc);
            let mut db = DofMapBuilder::new(lay.n_raw());
            constrain_positions_to_controls(&mut db, &mesh, &lay);
            for (c, cp) in mesh.control_points().iter().enumerate() {
                for k in 0..2 {
                    db.fix(lay.ctrl_pos(c, k), cp.reference[k]);
                    db.fix(lay.ctrl_vel(c, k), 0.0);
                }
            }
            // u = (1, 0) on every boundary (the plate only moves the mesh), v = 0 at the outlet
            for b in BOUNDARIES {
                for &n in mesh.boundary(b) {
                    if b != Boundary::Outlet {
                        db.fix(lay.vel(n, 0), 1.0);
                    }
                    db.fix(lay.vel(n, 1), 0.0);
                }
            }
            set_pressure_algebraic(&mut db, &lay);
            let motion = transverse_motion(&mesh, 0.3, 2.0, false);
            let upd: Vec<(Vec<(usize, f64)>, [f64; 2])> = (0..mesh.fluid.n_nodes())
                .map(|n| {
                    let (w, c) = mesh.update_weights(n);
                    (w.to_vec(), c)
                })
                .collect();
            let tf: OffsetFn = Box::new(move |t: f64, o: &mut Offsets| {
                let [p, pd, _] = motion(t);
                for (n, (w, c)) in upd.iter().enumerate() {
                    for k in 0..2 {
                        o.value[lay.pos(n, k)] = c[k] + w.iter().map(|&(j, wj)| wj * p[j][k]).sum::<f64>();
                        o.rate[lay.pos(n, k)] = w.iter().map(|&(j, wj)| wj * pd[j][k]).sum::<f64>();
                    }
                }
            });
            let model = FluidModel::new(mesh.fluid.clone(), lay, FluidKernel::new(25.2, 1.0), db, Some(tf)).unwrap();
            let mut q = model.state_from(|_| [1.0, 0.0], |_| 0.0);
            let mut st = Stepper::new(&model, scheme, 0.5, 0.1, 0.0, NewtonSettings { tol: 1e-12, ..Default::default() }).unwrap();
            let mut worst = 0.0f64;
            let mut moved = 0.0f64;
            for _ in 0..8 {
                st.step(&model, &mut q).unwrap();
                let (raw, _) = model.raw_state(st.t, &q, &vec![0.0; q.len()]);
                for n in 0..mesh.fluid.n_nodes() {
                    worst = worst.max((raw[lay.vel(n, 0)] - 1.0).abs()).max(raw[lay.vel(n, 1)].abs());
                    if let Some(m) = mesh.fluid.pressure_index(n) {
                        worst = worst.max(raw[lay.pres(m)].abs());
                    }
                    moved = moved.max((raw[lay.pos(n, 1)] - mesh.fluid.nodes[n][1]).abs());
                }
            }
            println!("GCL {scheme:?} {variant:?}: mesh moved by up to {moved:.3}, max deviation from uniform flow {worst:.2e}");
            assert!(moved > 0.2);
            assert!(worst < 1e-11, "{scheme:?} {variant:?}: {worst}");
        }
    }
}

#[test]
fn ale_shear_flow_exact_on_moving_mesh() {
    // u = (y, 0), p = 0 is an exact Navier-Stokes solution; interior nodes move
    // linearly in time with a non-uniform velocity V(X) (boundary fixed).
    // Nodal values follow u = y_node(t), so du/dt = St V_y must be cancelled by
    // the ALE term -Re St (V . grad) u exactly.
    let st_num = 0.7;
    let rect = RectMesh::uniform(0.0, 1.0, 0.0, 1.0, 6, 6).unwrap();
    let lay = FluidLayout::new(0, &rect.fluid, 0);
    let mut db = DofMapBuilder::new(lay.n_raw());
    fix_positions(&mut db, &rect.fluid, &lay);
    for &n in rect.left.iter().chain(&rect.right).chain(&rect.bottom).chain(&rect.top) {
        db.fix(lay.vel(n, 0), rect.fluid.nodes[n][1]);
        db.fix(lay.vel(n, 1), 0.0);
    }
    set_pressure_algebraic(&mut db, &lay);
    db.fix(lay.pres(0), 0.0);
    let vel = |x: [f64; 2]| {
        let b = (std::f64::consts::PI * x[0]).sin() * (std::f64::consts::PI * x[1]).sin();
        [0.25 * b, 0.3 * b * (1.0 + x[0])]
    };
    let nodes = rect.fluid.nodes.clone();
    let tf: OffsetFn = Box::new(move |t: f64, o: &mut Offsets| {
        for (n, x) in nodes.iter().enumerate() {
            let v = vel(*x);
            for k in 0..2 {
                o.value[lay.pos(n, k)] = x[k] + t * v[k];
                o.rate[lay.pos(n, k)] = v[k];
            }
        }
    });
    let model = FluidModel::new(rect.fluid.clone(), lay, FluidKernel::new(30.0, st_num), db, Some(tf)).unwrap();
    for scheme in [TimeScheme::Bdf2, TimeScheme::Midpoint] {
        let mut q = model.state_from(|x| [x[1], 0.0], |_| 0.0);
        let mut st = Stepper::new(&model, scheme, 0.5, 0.1, 0.0, NewtonSettings { tol: 1e-12, ..Default::default() }).unwrap();
        let mut worst = 0.0f64;
        for _ in 0..6 {
            st.step(&model, &mut q).unwrap();
            let (raw, _) = model.raw_state(st.t, &q, &vec![0.0; q.len()]);
            for n in 0..rect.fluid.n_nodes() {
                worst = worst.max((raw[lay.vel(n, 0)] - raw[lay.pos(n, 1)]).abs()).max(raw[lay.vel(n, 1)].abs());
            }
        }
        println!("ALE shear flow {scheme:?}: max nodal error {worst:.2e} after t = {:.2}", st.t);
        assert!(worst < 1e-11, "{scheme:?}: {worst}");
    }
}

#[test]
fn assembled_jacobian_with_shape_derivatives_matches_finite_differences() {
    let small = ChannelMeshOpts { n_splitter: 2, n_plate: 3, n_wake: 2, n_outlet: 2, n_side: 2, n_thickness: 1, ..Default::default() };
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        let g = geom(variant);
        let mesh = ChannelMesh::build(&g, variant, 1, &small).unwrap();
        let sh = CantileverShape::new(g.splitter, g.y0, g.plate, 0.15, 0.3).unwrap();
        let p = mesh.controls_for_centreline(|xi| sh.eval(xi));
        let params = ChannelFlowParams { re: 25.2, st: 1.3, u_upper: 1.0, u_lower: 0.7, ramp_time: 0.0 };
        let ch = ChannelFlow::new(mesh, params, PlateMotion::FreeControls).unwrap();
        let lay = ch.model.layout;
        let q0 = ch.initial_guess();
        let (mut raw, _) = ch.model.raw_state(0.0, &q0, &vec![0.0; q0.len()]);
        for (c, pc) in p.iter().enumerate() {
            for k in 0..2 {
                raw[lay.ctrl_pos(c, k)] = pc[k];
                raw[lay.ctrl_vel(c, k)] = 0.1 * ((c + k) as f64).sin();
            }
        }
        let mut q = ch.model.restrict(&raw);
        let n = q.len();
        for (i, v) in q.iter_mut().enumerate() {
            *v += 0.02 * ((i as f64) * 0.37).sin();
        }
        let qd: Vec<f64> = (0..n).map(|i| 0.05 * ((i as f64) * 0.71).cos()).collect();
        let res = check(&ch, 0.0, &q, &qd, 1e-6, 2000).unwrap();
        for b in &res.blocks {
            if b.jacobian_scale > 0.0 || b.mass_scale > 0.0 {
                println!(
                    "{variant:?} {:>18} <- {:<18} K {:.2e} (scale {:.1e})  C {:.2e} (scale {:.1e})",
                    b.rows, b.cols, b.jacobian_error, b.jacobian_scale, b.mass_error, b.mass_scale
                );
            }
        }
        println!("{variant:?}: n = {n}, worst K {:.2e}, C {:.2e}", res.worst_jacobian, res.worst_mass);
        // the shape-derivative blocks exist and are checked
        assert!(res.blocks.iter().any(|b| b.rows == "velocity" && b.cols == "control position" && b.jacobian_scale > 1e-3));
        assert!(res.blocks.iter().any(|b| b.rows == "velocity" && b.cols == "control position" && b.mass_scale > 1e-3));
        assert!(res.worst_jacobian < 1e-6 && res.worst_mass < 1e-6);
    }
}

#[test]
fn prescribed_plate_motion_channel_transient() {
    // the rigid-plate steady flow, then the plate oscillates transversally;
    // BDF2 steps at Re = 25.2, St = 0.8: the plate's fluid nodes follow the
    // node update of P(t) and carry u = St dP/dt
    use velum::models::channel::{ChannelFlow, ChannelFlowParams, PlateMotion};
    use velum::solvers::linear::{SparseLu, SymbolicFactor};
    use velum::solvers::newton;
    use velum::solvers::time::SteadyProblem;
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
        let mesh = ChannelMesh::build(&geom(variant), variant, 1, &ChannelMeshOpts::default()).unwrap();
        let motion = transverse_motion(&mesh, 0.2, 3.0, true);
        let check_motion = transverse_motion(&mesh, 0.2, 3.0, true);
        let params = ChannelFlowParams { re: 25.2, st: 0.8, u_upper: 1.0, u_lower: 1.0, ramp_time: 0.0 };
        let ch = ChannelFlow::new(mesh.clone(), params, PlateMotion::Prescribed(Box::new(motion))).unwrap();
        // at t = 0 the plate is at rest in its reference position: start from the rigid-plate flow
        let rigid = ChannelFlow::new(mesh.clone(), params, PlateMotion::Rigid).unwrap();
        let mut q = rigid.initial_guess();
        let sym = SymbolicFactor::new(velum::system::System::pattern(&rigid)).unwrap();
        let mut lu = SparseLu::new(&sym);
        newton::solve(&SteadyProblem { sys: &rigid, t: 0.0 }, &mut q, &sym, &mut lu, &NewtonSettings::default()).unwrap();
        let fr = rigid.plate_force(0.0, &q, &vec![0.0; q.len()]);
        assert_eq!(q.len(), velum::system::System::n_dofs(&ch));
        let mut st = Stepper::new(&ch, TimeScheme::Bdf2, 0.5, 0.05, 0.0, NewtonSettings::default()).unwrap();
        let lay = ch.model.layout;
        let mut lift_max = 0.0f64;
        for _ in 0..10 {
            st.step(&ch, &mut q).unwrap();
            let (raw, rate) = ch.model.raw_state(st.t, &q, &st.rate(&q));
            let [p, pd, _] = check_motion(st.t);
            let x = mesh.positions(&p);
            let mut e = 0.0f64;
            for n in 0..mesh.fluid.n_nodes() {
                for k in 0..2 {
                    e = e.max((raw[lay.pos(n, k)] - x[n][k]).abs());
                    if let Some(c) = mesh.node_control(n) {
                        e = e.max((raw[lay.vel(n, k)] - 0.8 * pd[c][k]).abs());
                    }
                }
            }
            assert!(e < 1e-13, "{variant:?}: boundary kinematics off by {e}");
            assert!(rate.iter().all(|v| v.is_finite()));
            assert!(mesh.fluid.min_jacobian(&x).min_det > 0.0);
            let f = ch.plate_force(st.t, &q, &st.rate(&q));
            lift_max = lift_max.max(f[1].abs());
        }
        println!("{variant:?}: drag at rest {:.6}, lift up to {lift_max:.3} while the plate oscillates", fr[0]);
        // the moving plate feels a transverse force (zero for the plate at rest)
        assert!(fr[1].abs() < 1e-8 && lift_max > 1.0);
    }
}
