//! Taylor-Hood ALE Navier-Stokes (placeholder; see issue 4).
