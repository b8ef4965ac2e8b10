//! Fuzz the Hill-type fibre and the activation step with arbitrary numbers:
//! activation stays finite in [min_activation, 1] for any (a, e, dt) and any
//! valid dynamics; fibre forces are finite for finite states in OpenSim's domain.
#![no_main]

use libfuzzer_sys::fuzz_target;
use myolattice::mechanics::{ActivationDynamics, HillFibre, HillParameters};

fn take(data: &mut &[u8]) -> f64 {
    let mut b = [0u8; 8];
    let n = data.len().min(8);
    b[..n].copy_from_slice(&data[..n]);
    *data = &data[n..];
    f64::from_le_bytes(b)
}

fuzz_target!(|data: &[u8]| {
    let mut d = data;
    let (a, e, dt) = (take(&mut d), take(&mut d), take(&mut d));
    let dynamics = ActivationDynamics {
        tau_activation: 1e-3 + take(&mut d).abs() % 1.0,
        tau_deactivation: 1e-3 + take(&mut d).abs() % 1.0,
        smoothing_b: 1e-3 + take(&mut d).abs() % 100.0,
        min_activation: take(&mut d).abs() % 0.5,
        max_substep: 1e-5 + take(&mut d).abs() % 1e-2,
    };
    if dynamics.validate().is_ok() {
        // bound the work: very long steps take up to dt / max_substep sub-steps
        let dt = if dt.abs() < 1.0 { dt } else { dt % 1.0 };
        let out = dynamics.step(a, e, dt);
        assert!(out.is_finite(), "step({a}, {e}, {dt}) = {out}");
        assert!((dynamics.min_activation..=1.0).contains(&out));
    }

    let (l, v, act) = (take(&mut d), take(&mut d), take(&mut d));
    let params = HillParameters {
        max_isometric_force: 1e-3 + take(&mut d).abs() % 1e4,
        optimal_length: 1e-3 + take(&mut d).abs() % 1.0,
        ..Default::default()
    };
    if let (Ok(fibre), true) = (
        HillFibre::new(params),
        l.is_finite() && v.is_finite() && act.is_finite(),
    ) {
        let lopt = params.optimal_length;
        let l = lopt * (0.2 + (l.abs() % 1.6));
        let v = lopt * 10.0 * (v % 1.0);
        let act = act.abs() % 1.0;
        let f = fibre.forces(l, v, act);
        for x in [
            f.active,
            f.passive_elastic,
            f.damping,
            f.d_force_d_length,
            f.d_force_d_velocity,
        ] {
            assert!(x.is_finite(), "{f:?}");
        }
        assert!(fibre.passive_energy(l).is_finite());
    }
});
