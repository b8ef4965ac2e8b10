//! Issue 3 point 6: the bundled soleus sits inside the published ranges and is
//! reproducible from the project's own code.
#![allow(clippy::needless_range_loop)]

use myolattice::architecture::soleus::{self, REGIONS, TARGET_VOLUME};
use myolattice::architecture::{
    fit_fibre_set, measure_fibres, sobol_seeds, FibreSet, FibreSummary, LengthUnit,
};
use myolattice::model::{Face, MuscleModel};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn model_file(r: usize) -> std::path::PathBuf {
    root().join("models").join(if r == 0 {
        "soleus.yaml".to_string()
    } else {
        format!("soleus_{}.yaml", REGIONS[r])
    })
}

#[test]
fn bundled_soleus_is_within_published_ranges() {
    let bundled = MuscleModel::bundled_soleus();
    assert_eq!(bundled.region, "posterior");
    assert_eq!(bundled.aponeuroses, vec![Face::U0, Face::U1]);
    let size = bundled.solid.size();
    assert!(size.iter().product::<usize>() <= 6 * 6 * 10, "{size:?}");
    assert_eq!(bundled.solid.degrees(), [3, 3, 3]);
    let mut total = 0.0;
    let mut weighted_pennation = 0.0;
    for r in 0..3 {
        let m = MuscleModel::load(model_file(r)).unwrap();
        assert_eq!(m.region, REGIONS[r]);
        let v = m.solid.volume();
        total += v;
        let s = FibreSummary::of(&measure_fibres(&m.solid, &sobol_seeds(256)).unwrap());
        eprintln!(
            "{}: {:.1} cm3, length {:.1} mm, pennation {:.1}/{:.1} deg",
            REGIONS[r],
            v * 1e6,
            s.length_m.mean * 1e3,
            s.pennation_start_deg.mean,
            s.pennation_end_deg.mean
        );
        assert!((0.030..=0.045).contains(&s.length_m.mean));
        assert!(s.length_m.min > 0.025 && s.length_m.max < 0.050);
        for p in [s.pennation_start_deg.mean, s.pennation_end_deg.mean] {
            assert!((20.0..=40.0).contains(&p), "{} pennation {p}", REGIONS[r]);
        }
        if r == 0 {
            assert!(
                (v / TARGET_VOLUME - 0.80).abs() < 0.02,
                "posterior fraction {}",
                v / TARGET_VOLUME
            );
            assert!(s.pennation_start_deg.min > 20.0 && s.pennation_start_deg.max < 40.0);
            assert!(s.pennation_end_deg.min > 20.0 && s.pennation_end_deg.max < 40.0);
            assert_eq!(m.solid, bundled.solid);
        }
        weighted_pennation += v * 0.5 * (s.pennation_start_deg.mean + s.pennation_end_deg.mean);
    }
    // whole muscle: 356 ± 58 cm³, pennation 31 ± 3° (Bolsterlee et al. 2018)
    assert!((total - 356e-6).abs() < 58e-6, "{total}");
    let p = weighted_pennation / total;
    assert!((p - 31.0).abs() < 3.0, "volume-weighted pennation {p}");
}

#[test]
fn data_and_models_are_reproducible() {
    let shape = soleus::calibrated_shape();
    let sets = soleus::digitise(&shape, &Default::default(), &[0, 1, 2]);
    for (r, set) in sets.iter().enumerate() {
        let path = root()
            .join("data")
            .join(format!("soleus_{}_fibres.csv", REGIONS[r]));
        let read = FibreSet::read_csv(&path, LengthUnit::Metre).unwrap();
        assert_eq!(read.len(), 1);
        let read = &read[0];
        assert_eq!(read.region, REGIONS[r]);
        assert_eq!(read.point_count(), set.point_count(), "{}", path.display());
        for (la, lb) in read.layers.iter().zip(&set.layers) {
            for (fa, fb) in la.fibres.iter().zip(&lb.fibres) {
                for (a, b) in fa.points.iter().zip(&fb.points) {
                    assert!(
                        (a - b).norm() < 1e-8,
                        "{}: data drifted from the generator",
                        path.display()
                    );
                }
            }
        }
    }
    // refit the posterior data: same control points as the bundled model
    let set = &FibreSet::read_csv(
        root().join("data/soleus_posterior_fibres.csv"),
        LengthUnit::Metre,
    )
    .unwrap()[0];
    let fit = fit_fibre_set(set, [6, 6, 10], [3, 3, 3]).unwrap();
    let bundled = MuscleModel::bundled_soleus();
    let worst = fit
        .solid
        .points()
        .iter()
        .zip(bundled.solid.points())
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6,
        "bundled model differs from a refit by {worst} m"
    );
    assert!(fit.residual.rms < 2e-4);
}
