use myolattice::mechanics::*;
use myolattice::model::MuscleModel;
fn main() {
    let model = MuscleModel::bundled_soleus();
    let mut cfg = MechanicsConfig::default();
    let args: Vec<String> = std::env::args().collect();
    if args.len() > 1 { cfg.tissue.youngs_modulus = args[1].parse().unwrap(); }
    if args.len() > 2 { cfg.aponeurosis.youngs_modulus = args[2].parse().unwrap(); }
    if args.len() > 3 { cfg.volume.enabled = args[3] == "1"; }
    let exc: f64 = if args.len() > 4 { args[4].parse().unwrap() } else { 1.0 };
    let mut m = Muscle::new(&model, &cfg).unwrap();
    let s0 = m.state().clone();
    let mean = |s: &MuscleState, f: &dyn Fn(&FibreState) -> f64| s.fibres.iter().map(f).sum::<f64>() / s.fibres.len() as f64;
    println!("rest: V={:.1} cm3 L={:.2} mm pen={:.2} deg fibres={} mtl={:.1}mm", s0.volume*1e6, mean(&s0,&|f|f.length)*1e3, mean(&s0,&|f|f.pennation).to_degrees(), s0.fibres.len(), s0.muscle_tendon_length*1e3);
    m.set_excitation(exc);
    let t = std::time::Instant::now();
    let mut maxerr: f64 = 0.0;
    let mut n = 0;
    for step in 0..1000 {
        match m.step() { Ok(_) => {}, Err(e) => { println!("ERR {e}"); break; } }
        n += 1;
        let s = m.state();
        maxerr = maxerr.max(s.volume_error.abs());
        if step % 50 == 49 || step < 5 {
            println!("t={:.3} |F|={:.1} Fz={:.1} dV={:.2e} L={:.2}mm pen={:.2} act={:.3} Fa={:.1} KE={:.2e} PE={:.3e}", s.time, s.force.norm(), s.force.z, s.volume_error, mean(s,&|f|f.length)*1e3, mean(s,&|f|f.pennation).to_degrees(), mean(s,&|f|f.activation), s.fibres.iter().map(|f|f.active_force).sum::<f64>(), s.kinetic_energy, s.potential_energy);
        }
    }
    println!("max |dV/V| = {maxerr:.2e}; {:.0} steps/s", n as f64 / t.elapsed().as_secs_f64());
}
