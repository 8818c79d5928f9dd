//! Timings of the element kernels, the fluid assembly and LU, and of the 2-d
//! plate in vacuo (one Newton step, one eigen solve, a time step). Prints
//! only: the timings of the whole stack with ratios between stages are
//! `velum bench` (docs/performance.md).
//!
//!     cargo run --release --example timings

use std::time::Instant;
use velum::assembly::{Assembled, Want};
use velum::case::{Case, ChannelSection};
use velum::elements::kernel::{ElemOut, Kernel};
use velum::io::Silent;
use velum::mesh::channel::{ChannelMesh, ChannelMeshOpts, ChannelVariant};
use velum::models::channel::{ChannelFlow, ChannelFlowParams, PlateMotion};
use velum::models::solid2d::Solid2d;
use velum::models::InVacuoModel;
use velum::physics::fluid::{FluidKernel, N_LOCAL};
use velum::solvers::linear::{SparseLu, SymbolicFactor};
use velum::studies::invacuo::{eigen, run, steady};
use velum::system::System;

fn solid_case(sets: &[&str]) -> Case {
    let s: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    Case::preset_with("invacuo_solid2d", &s).expect("the shipped case")
}

/// Fluid kernel per element (one thread); channel assembly (rayon) and LU refactorisation.
fn fluid_timings() {
    // kernel
    for shape in [true, false] {
        let mut k = FluidKernel::new(25.2, 1.0);
        k.shape_derivatives = shape;
        let mut q = vec![0.0; N_LOCAL];
        for a in 0..9 {
            q[22 + 2 * a] = (a % 3) as f64 * 0.5 + 0.01 * a as f64;
            q[23 + 2 * a] = (a / 3) as f64 * 0.4;
            q[2 * a] = 1.0 + 0.1 * a as f64;
        }
        let qd = vec![0.01; N_LOCAL];
        let mut out = ElemOut::new(N_LOCAL);
        let n = 20000;
        let t = Instant::now();
        for _ in 0..n {
            out.reset(N_LOCAL, true);
            k.eval(0, &q, &qd, &mut out);
        }
        println!("kernel (K, C, shape derivatives {shape}): {:.2} us per element", 1e6 * t.elapsed().as_secs_f64() / n as f64);
    }
    println!("rayon threads: {}", rayon::current_num_threads());
    for level in [2u32, 3] {
        for motion in ["rigid", "free controls"] {
            let g = ChannelSection::default();
            let mesh = ChannelMesh::build(&g, ChannelVariant::Thick, level, &ChannelMeshOpts::default()).unwrap();
            let p = ChannelFlowParams { re: 25.2, st: 1.0, u_upper: 1.0, u_lower: 1.0, ramp_time: 0.0 };
            let ch = ChannelFlow::new(mesh, p, if motion == "rigid" { PlateMotion::Rigid } else { PlateMotion::FreeControls }).unwrap();
            let q = ch.initial_guess();
            let z = vec![0.0; q.len()];
            let mut a = Assembled::default();
            ch.assemble(0.0, &q, &z, Want::ALL, &mut a).unwrap();
            let reps = 5;
            let t = Instant::now();
            for _ in 0..reps {
                ch.assemble(0.0, &q, &z, Want::ALL, &mut a).unwrap();
            }
            let ta = t.elapsed().as_secs_f64() / reps as f64;
            let t = Instant::now();
            for _ in 0..reps {
                ch.assemble(0.0, &q, &z, Want::RESIDUAL, &mut a).unwrap();
            }
            let tr = t.elapsed().as_secs_f64() / reps as f64;
            let mut tl = f64::NAN;
            if motion == "rigid" {
                ch.assemble(0.0, &q, &z, Want::ALL, &mut a).unwrap();
                let sym = SymbolicFactor::new(ch.pattern()).unwrap();
                let mut lu = SparseLu::new(&sym);
                lu.factor(&a.k).unwrap();
                let t = Instant::now();
                for _ in 0..3 {
                    lu.factor(&a.k).unwrap();
                }
                tl = t.elapsed().as_secs_f64() / 3.0;
            }
            println!("level {level} ({motion}): n = {}, nnz = {}, elements {}: assembly K+C+r {:.4} s, residual only {:.4} s, numeric LU (refactor) {:.4} s",
                ch.n_dofs(), ch.model.asm.nnz(), ch.mesh.fluid.n_elems(), ta, tr, tl);
        }
    }
}

/// The shipped 2-d plate mesh in vacuo: one Newton step, one eigen solve, time steps.
fn solid_timings() {
    use velum::assembly::{Assembled, Want};
    use velum::solvers::linear::{SparseLu, SymbolicFactor};
    use velum::system::System;
    let case = solid_case(&["load.kind=\"none\""]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let q = m.initial_state();
    let z = vec![0.0; q.len()];
    let t = std::time::Instant::now();
    let sym = SymbolicFactor::new(m.pattern()).unwrap();
    let t_sym = t.elapsed().as_secs_f64();
    let mut lu = SparseLu::new(&sym);
    let reps = 10;
    let (mut ta, mut tl, mut ts) = (0.0, 0.0, 0.0);
    for _ in 0..reps {
        let t = std::time::Instant::now();
        let mut a = Assembled::default();
        m.assemble(0.0, &q, &z, Want::ALL, &mut a).unwrap();
        ta += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        lu.factor(&a.k).unwrap();
        tl += t.elapsed().as_secs_f64();
        let mut b = vec![1.0; q.len()];
        let t = std::time::Instant::now();
        lu.checked_solve(&mut b).unwrap();
        ts += t.elapsed().as_secs_f64();
    }
    let r = reps as f64;
    eprintln!("shipped mesh: {} unknowns, {} nonzeros; symbolic LU {:.1} ms; per Newton step: assembly {:.2} ms, numeric LU {:.2} ms, solve+check {:.2} ms",
        m.n_dofs(), m.asm.nnz(), 1e3 * t_sym, 1e3 * ta / r, 1e3 * tl / r, 1e3 * ts / r);
    let t = std::time::Instant::now();
    let res = eigen(&mut m, &case).unwrap();
    eprintln!(
        "eigen (nev {}, 1 shift): total {:.3} s = assembly {:.3} + LU {:.3} + Arnoldi {:.3} (+ steady/setup); wall {:.3} s",
        case.eigen.nev,
        res.total_seconds,
        res.assembly_seconds,
        res.lu_seconds,
        res.arnoldi_seconds,
        t.elapsed().as_secs_f64()
    );
    let case = solid_case(&["time.steps=40"]);
    let mut m = Solid2d::from_case(&case).unwrap();
    let st = steady(&mut m, &case, &Silent).unwrap();
    eprintln!("steady mode-2 eta0 = 0.04: {} Newton iterations in {:.3} s", st.newton_iterations_total, st.seconds);
    let rr = run(&mut m, &case, &Silent, 0).unwrap();
    eprintln!("run: {:.1} ms per time step ({:.2} Newton iterations per step)", 1e3 * rr.seconds_per_step, rr.newton_iterations_mean);
}

fn main() {
    fluid_timings();
    solid_timings();
}
