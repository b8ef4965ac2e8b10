//! Synthesises the bundled human soleus: digitized fibre sets in `data/` and
//! fitted models in `models/` (see `myolattice::architecture::soleus` for the
//! geometry and its sources).
//!
//! ```text
//! cargo run --release --example make_soleus [-- OUT_DIR]
//! ```
//! writes `OUT_DIR/data/soleus_{posterior,anterior,marginal}_fibres.csv` and
//! `OUT_DIR/models/soleus.yaml` (posterior region, the bundled default) plus
//! `soleus_anterior.yaml` and `soleus_marginal.yaml`. `OUT_DIR` defaults to the
//! crate root.

use std::path::PathBuf;

use myolattice::architecture::soleus::{self, REGIONS};
use myolattice::architecture::{
    fit_fibre_set, measure_fibres, sobol_seeds, FibreSet, FibreSummary,
};
use myolattice::model::MuscleModel;

/// Lattice sizes [u, v, w] per region (cubic in every direction).
const LATTICES: [[usize; 3]; 3] = [[6, 6, 10], [5, 4, 6], [5, 4, 6]];

fn main() -> anyhow::Result<()> {
    let root = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    std::fs::create_dir_all(root.join("data"))?;
    std::fs::create_dir_all(root.join("models"))?;
    let shape = soleus::calibrated_shape();
    println!("calibrated shape: {shape:?}");
    let sets = soleus::digitise(&shape, &Default::default(), &[0, 1, 2]);
    let mut total = 0.0;
    for (r, set) in sets.iter().enumerate() {
        let csv_name = format!("soleus_{}_fibres.csv", REGIONS[r]);
        let comment = [
            format!("Synthetic digitized fascicles of the human soleus, {} region.", REGIONS[r]),
            "Made by examples/make_soleus.rs (myolattice::architecture::soleus); SI metres.".to_string(),
            "Geometry calibrated to Bolsterlee et al. 2018 PeerJ 6:e4610 (356 cm3, posterior ~80 %).".to_string(),
        ];
        let comment: Vec<&str> = comment.iter().map(|s| s.as_str()).collect();
        std::fs::write(
            root.join("data").join(&csv_name),
            FibreSet::to_csv_string(std::slice::from_ref(set), &comment),
        )?;
        let fit = fit_fibre_set(set, LATTICES[r], [3, 3, 3])?;
        let vol = fit.solid.volume();
        total += vol;
        let m = measure_fibres(&fit.solid, &sobol_seeds(512))?;
        let s = FibreSummary::of(&m);
        println!(
            "{:>9}: {} fibres, {} points; lattice {:?}; fit rms {:.3} mm max {:.3} mm; volume {:.1} cm3; \
             length {:.1} ± {:.1} mm [{:.1}, {:.1}]; pennation start {:.1} ± {:.1}° [{:.1}, {:.1}], end {:.1} ± {:.1}° [{:.1}, {:.1}]",
            REGIONS[r],
            set.fibre_count(),
            set.point_count(),
            LATTICES[r],
            fit.residual.rms * 1e3,
            fit.residual.max * 1e3,
            vol * 1e6,
            s.length_m.mean * 1e3,
            s.length_m.sd * 1e3,
            s.length_m.min * 1e3,
            s.length_m.max * 1e3,
            s.pennation_start_deg.mean,
            s.pennation_start_deg.sd,
            s.pennation_start_deg.min,
            s.pennation_start_deg.max,
            s.pennation_end_deg.mean,
            s.pennation_end_deg.sd,
            s.pennation_end_deg.min,
            s.pennation_end_deg.max,
        );
        let (name, file) = if r == 0 {
            ("soleus".to_string(), "soleus.yaml".to_string())
        } else {
            (
                format!("soleus_{}", REGIONS[r]),
                format!("soleus_{}.yaml", REGIONS[r]),
            )
        };
        let mut model = MuscleModel::new(&name, REGIONS[r], fit.solid.clone());
        model.description = format!(
            "Human soleus, {} region: synthetic digitized fascicles (data/{csv_name}, \
             examples/make_soleus.rs) fitted with a cubic {}x{}x{} lattice (fit rms {:.3} mm). \
             Geometry: myolattice::architecture::soleus, calibrated to Bolsterlee et al. 2018 PeerJ 6:e4610 \
             (whole soleus 356 cm3, posterior ~80 %, fascicles ~37 mm, pennation ~31 deg). \
             Volume {:.1} cm3, fascicle length {:.1} mm, pennation {:.1}/{:.1} deg (U0/U1). \
             u: anterior aponeurosis (U0) -> posterior aponeurosis (U1); v: medial -> lateral; w: along the belly.",
            REGIONS[r],
            LATTICES[r][0],
            LATTICES[r][1],
            LATTICES[r][2],
            fit.residual.rms * 1e3,
            vol * 1e6,
            s.length_m.mean * 1e3,
            s.pennation_start_deg.mean,
            s.pennation_end_deg.mean,
        );
        model.save(root.join("models").join(&file))?;
        // the saved file must load and validate
        MuscleModel::load(root.join("models").join(&file))?;
    }
    println!("total volume {:.1} cm3", total * 1e6);
    Ok(())
}
