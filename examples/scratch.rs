use velum::case::ChannelSection;
use velum::mesh::channel::*;
fn main() {
    let deg = std::f64::consts::PI/180.0;
    for lean in [0.05, 0.1, 0.15, 0.2] {
    for variant in [ChannelVariant::Thick, ChannelVariant::Slit] {
    let mut g = ChannelSection::default();
    if variant == ChannelVariant::Slit { g.thickness = 0.0; }
    for level in [1, 3] {
    let opts = ChannelMeshOpts { column_lean: lean, ..Default::default() };
    let mesh = ChannelMesh::build(&g, variant, level, &opts).unwrap();
    let mut worst = (f64::INFINITY, 0.0, 0.0);
    for d in [-0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4] { for th in [-45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0] {
        let sh = CantileverShape::new(g.splitter, g.y0, g.plate, d, th*deg).unwrap();
        let wmax = (0..=100).map(|i| (sh.eval(1.6*i as f64/100.0).0[1]-0.5).abs()).fold(0.0f64, f64::max);
        if wmax > 0.4 + 1e-9 { continue; }
        let p = mesh.controls_for_centreline(|xi| sh.eval(xi));
        let x = mesh.positions(&p);
        let st = mesh.fluid.min_jacobian(&x);
        if st.min_ratio < worst.0 { worst = (st.min_ratio, d, th); }
    }}
    let r = mesh.fluid.min_jacobian(&mesh.fluid.nodes);
    println!("lean {lean} {variant:?} L{level}: worst {:.3} at ({}, {}); ref min det {:.2e}", worst.0, worst.1, worst.2, r.min_det);
    }}}
}
