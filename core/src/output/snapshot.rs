//! Mesh snapshots for ParaView: the deformed mesh with point and cell data.

use crate::error::Result;
use crate::io::{write_vtu, Values, VtuData, VtuFormat};
use crate::solver::{solid, Simulation};
use std::path::Path;

/// Write the current state of `sim` as a binary VTU file.
///
/// Points are the current positions; point data `displacement` \[m\] and `velocity`
/// [m/s]; cell data `von_mises` \[Pa\] (of the Cauchy stress), `strain_energy` \[J\],
/// `damage` (the largest damage D of the CIE points on the tet's faces: 0 for a tet with
/// no CIE, 1 once one face's CIE has failed), `chi` (the mode mix of that most damaged
/// point, -1 where none initiated), `fragment_id` (the smallest tet id of the tet's
/// fragment, see [`crate::fragments`]), `region_tag` and `input_id` (the tet's id in the
/// input mesh: the model's tets are in Morton order, see [`crate::mesh::reorder`]).
pub fn write_snapshot(sim: &Simulation, path: &Path) -> Result<()> {
    let m = &sim.model;
    let law = sim.scene.material.solid.as_ref();
    let points = m.x.clone();
    let tets: Vec<[usize; 4]> = m.tets.iter().map(|t| t.map(|v| v as usize)).collect();
    let mut data = VtuData::new(points, tets);
    let disp: Vec<f64> =
        m.x.iter()
            .zip(&m.x0)
            .flat_map(|(x, x0)| [x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]])
            .collect();
    let vel: Vec<f64> = m.v.iter().flat_map(|v| *v).collect();
    data.point_array("displacement", 3, Values::F64(disp));
    data.point_array("velocity", 3, Values::F64(vel));
    let vm: Vec<f64> = (0..m.tets.len())
        .map(|e| solid::von_mises(law, m, &m.x, e))
        .collect();
    let mut damage = vec![0.0f64; m.tets.len()];
    let mut chi = vec![-1.0f64; m.tets.len()];
    for (c, s) in sim.ws.cie_slots.iter().enumerate() {
        let (k, d) = s
            .damage
            .iter()
            .enumerate()
            .fold((0, -1.0), |b, (k, &d)| if d > b.1 { (k, d) } else { b });
        for &t in &m.cie_tets[c] {
            let t = t as usize;
            if d > damage[t] {
                damage[t] = d;
                chi[t] = s.chi[k];
            }
        }
    }
    data.cell_array("von_mises", 1, Values::F64(vm));
    data.cell_array("strain_energy", 1, Values::F64(sim.ws.tet_energy.clone()));
    data.cell_array("damage", 1, Values::F64(damage));
    data.cell_array("chi", 1, Values::F64(chi));
    data.cell_array("region_tag", 1, Values::I64(m.tet_tag.clone()));
    data.cell_array(
        "input_id",
        1,
        Values::I64(m.tet_input_id.iter().map(|&e| e as i64).collect()),
    );
    let frag: Vec<i64> = sim
        .current_fragments()
        .labels()
        .iter()
        .map(|&l| l as i64)
        .collect();
    data.cell_array("fragment_id", 1, Values::I64(frag));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    }
    write_vtu(path, &data, VtuFormat::Binary)
}
