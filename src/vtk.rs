//! VTK XML (.vtu) output of fields on (deformed) meshes. Placeholder.
