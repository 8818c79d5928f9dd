#!/usr/bin/python3
"""The SLEPc + MUMPS peer of velum's eigen stage (`velum bench`, docs/performance.md).

Solves J x = lambda M x near one shift s on the matrices `velum eigen
--export-matrices DIR` writes (DIR/J.mtx, DIR/M.mtx), the way a stability
researcher would: SLEPc's Krylov-Schur on the shift-invert spectral
transformation (J - s M)^{-1} M (ST sinvert, KSP preonly, PC lu with MUMPS),
target s, nev pairs nearest to it, tolerance tol, one thread.

Then MUMPS alone on A = J - s M: factorisation time, entries in the factors
(INFOG(29)), ordering chosen (INFOG(7)) and the mean time of one solve.

Prints one JSON object on stdout. Needs Debian's complex builds (PETSc and
SLEPc 3.18): apt-get install python3-slepc4py-complex python3-petsc4py-complex python3-slepc4py python3-petsc4py,
and PETSC_DIR / SLEPC_DIR set to them (this script sets them when unset).

usage: slepc_peer.py DIR --shift RE,IM [--nev 6] [--tol 1e-10] [--solves 20]
       slepc_peer.py --check
"""

import argparse
import json
import os
import sys
import time

_ENV = {
    "PETSC_DIR": "/usr/lib/petscdir/petsc3.18/x86_64-linux-gnu-complex",
    "SLEPC_DIR": "/usr/lib/slepcdir/slepc3.18/x86_64-linux-gnu-complex",
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}
if any(k not in os.environ for k in _ENV):
    # Debian's petsc4py.pth reads PETSC_DIR when the interpreter starts: re-run with it set
    os.execve(sys.executable, [sys.executable] + sys.argv, {**_ENV, **os.environ})

import numpy as np  # noqa: E402
import petsc4py  # noqa: E402

petsc4py.init([sys.argv[0]])
from petsc4py import PETSc  # noqa: E402
import slepc4py  # noqa: E402

slepc4py.init([sys.argv[0]])
from slepc4py import SLEPc  # noqa: E402


def read_mtx(path):
    """Matrix Market coordinate real general -> (n, rows, cols, vals), 0-based."""
    with open(path) as f:
        line = f.readline()
        if not line.startswith("%%MatrixMarket matrix coordinate real general"):
            raise SystemExit(f"{path}: not a real general coordinate Matrix Market file")
        line = f.readline()
        while line.startswith("%"):
            line = f.readline()
        nr, nc, nnz = (int(t) for t in line.split())
        data = np.loadtxt(f, dtype=np.float64, ndmin=2)
    if nr != nc or data.shape[0] != nnz:
        raise SystemExit(f"{path}: expected a square matrix with {nnz} entries")
    return nr, data[:, 0].astype(np.int64) - 1, data[:, 1].astype(np.int64) - 1, data[:, 2]


def petsc_csr(n, rows, cols, vals):
    """A PETSc AIJ matrix (complex scalars) from coordinates (repeated entries summed)."""
    order = np.lexsort((cols, rows))
    r, c, v = rows[order], cols[order], vals[order]
    keep = np.ones(len(r), dtype=bool)
    keep[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
    starts = np.flatnonzero(keep)
    vsum = np.add.reduceat(v, starts) if len(v) else v
    r, c = r[starts], c[starts]
    indptr = np.zeros(n + 1, dtype=PETSc.IntType)
    np.add.at(indptr, r + 1, 1)
    indptr = np.cumsum(indptr).astype(PETSc.IntType)
    a = PETSc.Mat().createAIJ(size=(n, n), csr=(indptr, c.astype(PETSc.IntType), vsum.astype(PETSc.ScalarType)), comm=PETSc.COMM_SELF)
    a.assemble()
    return a


def mumps_pc(ksp):
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("lu")
    pc.setFactorSolverType("mumps")
    return pc


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?")
    ap.add_argument("--shift", help="RE,IM")
    ap.add_argument("--check", action="store_true", help="print the peer's versions and exit")
    ap.add_argument("--nev", type=int, default=6)
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--solves", type=int, default=20)
    args = ap.parse_args()
    if args.check:
        print(f"SLEPc {'.'.join(map(str, SLEPc.Sys.getVersion()))}, PETSc {'.'.join(map(str, PETSc.Sys.getVersion()))}, scalars {PETSc.ScalarType.__name__}")
        return
    if args.dir is None or args.shift is None:
        ap.error("DIR and --shift are required")
    if PETSc.ScalarType is not np.complex128:
        raise SystemExit("petsc4py is a real build: set PETSC_DIR to the complex one")
    sre, sim = (float(t) for t in args.shift.split(","))
    s = complex(sre, sim)

    n, jr, jc, jv = read_mtx(os.path.join(args.dir, "J.mtx"))
    nm, mr, mc, mv = read_mtx(os.path.join(args.dir, "M.mtx"))
    if nm != n:
        raise SystemExit("J and M differ in size")
    jmat = petsc_csr(n, jr, jc, jv)
    mmat = petsc_csr(n, mr, mc, mv)

    # 1. the eigen stage: Krylov-Schur, shift-invert with MUMPS
    t0 = time.perf_counter()
    c0 = time.process_time()
    eps = SLEPc.EPS().create(comm=PETSc.COMM_SELF)
    eps.setOperators(jmat, mmat)
    eps.setProblemType(SLEPc.EPS.ProblemType.GNHEP)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(nev=args.nev)
    eps.setTolerances(tol=args.tol, max_it=1000)
    eps.setTarget(s)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
    st = eps.getST()
    st.setType(SLEPc.ST.Type.SINVERT)
    st.setShift(s)
    mumps_pc(st.getKSP())
    t_setup0 = time.perf_counter()
    eps.setUp()
    t_setup = time.perf_counter() - t_setup0
    eps.solve()
    eps_seconds = time.perf_counter() - t0
    eps_cpu_seconds = time.process_time() - c0
    nconv = eps.getConverged()
    ncv = eps.getDimensions()[1]
    its = eps.getIterationNumber()


    eigs = []
    xr, _ = jmat.createVecs()
    xi, _ = jmat.createVecs()
    rj, _ = jmat.createVecs()
    rm, _ = jmat.createVecs()
    for i in range(nconv):
        lam = eps.getEigenpair(i, xr, xi)
        # residual ||J x - lambda M x|| / ||x|| computed here, not SLEPc's estimate
        jmat.mult(xr, rj)
        mmat.mult(xr, rm)
        rj.axpy(-lam, rm)
        eigs.append({"re": lam.real, "im": lam.imag, "residual": rj.norm() / max(xr.norm(), 1e-300)})
    eigs.sort(key=lambda e: abs(complex(e["re"], e["im"]) - s))

    # 2. MUMPS alone on A = J - s M
    a = jmat.copy()
    a.axpy(-s, mmat, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
    ksp = PETSc.KSP().create(comm=PETSc.COMM_SELF)
    ksp.setOperators(a)
    mumps_pc(ksp)
    t1 = time.perf_counter()
    c1 = time.process_time()
    ksp.setUp()
    factor_seconds = time.perf_counter() - t1
    factor_cpu_seconds = time.process_time() - c1
    f = ksp.getPC().getFactorMatrix()
    factor_entries = int(f.getMumpsInfog(29))
    ordering = int(f.getMumpsInfog(7))
    b, x = a.createVecs()
    b.setRandom()
    t2 = time.perf_counter()
    for _ in range(args.solves):
        ksp.solve(b, x)
    solve_seconds = (time.perf_counter() - t2) / max(args.solves, 1)
    r = b.duplicate()
    a.mult(x, r)
    r.axpy(-1.0, b)
    orderings = {0: "AMD", 1: "user", 2: "AMF", 3: "SCOTCH", 4: "PORD", 5: "METIS", 6: "QAMD"}
    out = {
        "peer": f"SLEPc {'.'.join(map(str, SLEPc.Sys.getVersion()))} Krylov-Schur + MUMPS (PETSc {'.'.join(map(str, PETSc.Sys.getVersion()))})",
        "unknowns": n,
        "shift": [sre, sim],
        "nev": args.nev,
        "tol": args.tol,
        "ncv": ncv,
        "eps_seconds": eps_seconds,
        "eps_cpu_seconds": eps_cpu_seconds,
        "eps_setup_seconds": t_setup,
        "eps_restarts": its,
        "n_converged": nconv,
        "eigenvalues": eigs,
        "mumps_factor_seconds": factor_seconds,
        "mumps_factor_cpu_seconds": factor_cpu_seconds,
        "mumps_solve_seconds": solve_seconds,
        "mumps_factor_entries": factor_entries,
        "mumps_ordering": orderings.get(ordering, str(ordering)),
        "mumps_solve_residual": r.norm() / max(b.norm(), 1e-300),
    }
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
