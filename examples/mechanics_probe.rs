//! Measures the muscle-level figures of issue 17 on the bundled soleus (a development probe).
//! `cargo run --release --example mechanics_probe -- [old]`
use myolattice::mechanics::{InsertionMode, MechanicsConfig, Muscle, MuscleState};
use myolattice::model::MuscleModel;

fn mean(s: &MuscleState, f: impl Fn(&myolattice::mechanics::FibreState) -> f64) -> f64 {
    s.fibres.iter().map(f).sum::<f64>() / s.fibres.len() as f64
}
fn fibre_sum(s: &MuscleState) -> f64 {
    s.fibres
        .iter()
        .map(|f| (f.active_force + f.passive_force) * f.pennation.cos())
        .sum()
}
fn base(old: bool) -> MechanicsConfig {
    let mut c = if old {
        MechanicsConfig::legacy()
    } else {
        MechanicsConfig::default()
    };
    for a in std::env::args().skip(1) {
        if let Some((k, v)) = a.split_once('=') {
            let v: f64 = v.parse().unwrap();
            match k {
                "bulk" => c.tissue.bulk_modulus = v,
                "mu" => c.tissue.shear_modulus = v,
                "apo_t" => c.aponeurosis.thickness = v,
                "apo_e" => c.aponeurosis.youngs_modulus = v,
                "vol" => c.volume.bulk_modulus = v,
                "md" => c.mass_damping = v,
                "w1" => c.origin.w[1] = v,
                "links" => c.tissue.youngs_modulus = v,
                _ => panic!("unknown {k}"),
            }
        }
    }
    c
}
fn rise(cfg: &MechanicsConfig, model: &MuscleModel) -> (f64, f64) {
    let mut m = Muscle::new(model, cfg).unwrap();
    m.set_excitation(1.0);
    let n = (0.5 / cfg.dt).round() as usize;
    let mut tr = Vec::with_capacity(n);
    for _ in 0..n {
        m.step().unwrap();
        tr.push((m.state().time, m.tension()));
    }
    let fin = tr.last().unwrap().1;
    let cross = |lvl: f64| {
        let i = tr.iter().position(|p| p.1 >= lvl * fin).unwrap();
        if i == 0 {
            return tr[0].0;
        }
        let (a, b) = (tr[i - 1], tr[i]);
        a.0 + (lvl * fin - a.1) / (b.1 - a.1) * (b.0 - a.0)
    };
    (cross(0.9) - cross(0.1), fin)
}
fn dims(m: &Muscle) -> (f64, f64) {
    let s = m.current_solid();
    let wd = |u: f64| {
        (0..5)
            .map(|n| {
                let w = 0.3 + 0.1 * n as f64;
                (s.eval(u, 1.0, w) - s.eval(u, 0.0, w)).norm()
            })
            .sum::<f64>()
            / 5.0
    };
    println!(
        "    widths at u=0, 0.5, 1: {:.2} {:.2} {:.2} mm",
        wd(0.0) * 1e3,
        wd(0.5) * 1e3,
        wd(1.0) * 1e3
    );
    let width = wd(0.5);
    let length = (s.eval(0.5, 0.5, 1.0) - s.eval(0.5, 0.5, 0.0)).norm();
    let arc = |u: f64| {
        (0..40)
            .map(|n| {
                (s.eval(u, 0.5, (n + 1) as f64 / 40.0) - s.eval(u, 0.5, n as f64 / 40.0)).norm()
            })
            .sum::<f64>()
    };
    println!(
        "    aponeurosis mid-line lengths U0 {:.2} U1 {:.2} mm",
        arc(0.0) * 1e3,
        arc(1.0) * 1e3
    );
    (width, length)
}
fn block(sliding: bool) {
    use myolattice::mechanics::OriginConfig;
    use myolattice::model::Face;
    use myolattice::spline::BSplineSolid;
    // parallel-fibred block: fibres along u (x), 40 mm long, 20 x 20 mm cross-section
    let solid = BSplineSolid::from_box(
        [5, 4, 4],
        [3, 3, 3],
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::new(0.04, 0.02, 0.02),
    );
    let model = MuscleModel::new("block", "block", solid);
    for dl in [-20.0, -10.0, 0.0, 10.0, 20.0, 24.0] {
        let mut c = MechanicsConfig {
            origin: OriginConfig::whole_face(),
            ..Default::default()
        };
        c.insertion.tendon_edge = Face::U1;
        c.origin.sliding = sliding;
        c.insertion.sliding = sliding;
        c.insertion.mode = InsertionMode::Prescribed;
        c.activation.min_activation = 0.0;
        c.insertion.trajectory = vec![[0.0, 0.0], [0.2, dl * 1e-3]];
        let mut m = Muscle::new(&model, &c).unwrap();
        for _ in 0..350 {
            m.step().unwrap();
        }
        let lf = m.state().fibres.iter().map(|f| f.length).sum::<f64>() / m.fibre_count() as f64;
        let lopt = m.fibre_model(0).params().optimal_length;
        let fmax: f64 = (0..m.fibre_count())
            .map(|i| m.fibre_model(i).params().max_isometric_force)
            .sum();
        let p = m.tension();
        m.set_excitation(1.0);
        for _ in 0..350 {
            m.step().unwrap();
        }
        let lfa = m.state().fibres.iter().map(|f| f.length).sum::<f64>() / m.fibre_count() as f64;
        println!("block dL {dl:+5.1} mm: l/Lopt {:.3} (excursion {:.3} mm/mm), passive {:.3} Fmax, total {:.3} Fmax, l/Lopt active {:.3}",
            lf / lopt, if dl != 0.0 { (lf - lopt) / (dl * 1e-3) } else { f64::NAN }, p / fmax, m.tension() / fmax, lfa / lopt);
    }
}
fn main() {
    if std::env::args().any(|a| a == "block") {
        block(false);
        return;
    }
    if std::env::args().any(|a| a == "block_slide") {
        block(true);
        return;
    }
    let old = std::env::args().any(|a| a == "old");
    let model = MuscleModel::bundled_soleus();
    let t0 = std::time::Instant::now();
    // isometric MVC
    let cfg = base(old);
    let mut m = Muscle::new(&model, &cfg).unwrap();
    let rest = m.state().clone();
    let th0 = m.thickness();
    m.set_excitation(1.0);
    for _ in 0..500 {
        m.step().unwrap();
    }
    let s = m.state().clone();
    println!("isometric MVC tension {:.0} N, fibre sum {:.0} N, share {:.3}, vol err {:.2e}, thickness {:+.2}%",
        m.tension(), fibre_sum(&s), m.tension() / fibre_sum(&s), s.volume_error, (m.thickness()/th0-1.0)*100.0);
    println!(
        "  pennation {:.2} -> {:.2} deg, fibres {:+.1}%",
        mean(&rest, |f| f.pennation).to_degrees(),
        mean(&s, |f| f.pennation).to_degrees(),
        (mean(&s, |f| f.length) / mean(&rest, |f| f.length) - 1.0) * 100.0
    );
    // activation sweep share
    for e in [0.1, 0.3, 0.6] {
        let mut m = Muscle::new(&model, &cfg).unwrap();
        m.set_excitation(e);
        for _ in 0..500 {
            m.step().unwrap();
        }
        let s = m.state();
        println!(
            "  e {e}: tension {:.0} N share {:.3}",
            m.tension(),
            m.tension() / fibre_sum(s)
        );
    }
    // tendon 430 N/mm
    let mut c = base(old);
    c.insertion.mode = InsertionMode::Tendon;
    c.insertion.tendon_stiffness = 4.3e5;
    let mut m = Muscle::new(&model, &c).unwrap();
    let rest = m.state().clone();
    let th0 = m.thickness();
    let d0 = dims(&m);
    m.set_excitation(1.0);
    let mut worst: f64 = 0.0;
    for _ in 0..600 {
        let s = m.step().unwrap();
        worst = worst.max(s.volume_error.abs());
    }
    let s = m.state().clone();
    let d1 = dims(&m);
    println!(
        "  width {:.2} -> {:.2} mm, length {:.2} -> {:.2} mm",
        d0.0 * 1e3,
        d1.0 * 1e3,
        d0.1 * 1e3,
        d1.1 * 1e3
    );
    println!("tendon 430 N/mm: tension {:.0} N share {:.3}; pennation {:.2} -> {:.2} deg ({:+.2}); fibres {:+.1}%; thickness {:.2} -> {:.2} mm ({:+.2}%); max vol err {:.2e}",
        m.tension(), m.tension()/fibre_sum(&s), mean(&rest,|f|f.pennation).to_degrees(), mean(&s,|f|f.pennation).to_degrees(),
        (mean(&s,|f|f.pennation)-mean(&rest,|f|f.pennation)).to_degrees(),
        (mean(&s,|f|f.length)/mean(&rest,|f|f.length)-1.0)*100.0, th0*1e3, m.thickness()*1e3, (m.thickness()/th0-1.0)*100.0, worst);
    // rise times
    let quick = std::env::args().any(|a| a == "rise");
    let iso_only = std::env::var("ISO").is_ok();
    for (mode, k) in [
        (InsertionMode::Isometric, 0.0),
        (InsertionMode::Tendon, 4.3e5),
    ] {
        let dts: Vec<f64> = std::env::var("DTS")
            .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
            .unwrap_or(vec![1e-3, 1e-4]);
        for &dt in &dts {
            if iso_only && k > 0.0 {
                continue;
            }
            let mut c = base(old);
            c.dt = dt;
            c.insertion.mode = mode;
            if k > 0.0 {
                c.insertion.tendon_stiffness = k;
            }
            let (r, f) = rise(&c, &model);
            println!(
                "rise {mode:?} dt {dt}: {:.1} ms (final {:.0} N)",
                r * 1e3,
                f
            );
        }
    }
    if quick {
        return;
    }
    // force-length
    println!("dL mm, passive N, total N, active N, mean l/Lopt(passive), mean l/Lopt(active)");
    let mut pl = Vec::new();
    for dl in [-10.0, -5.0, 0.0, 5.0, 10.0, 15.0, 20.0, 30.0] {
        let mut c = base(old);
        c.insertion.mode = InsertionMode::Prescribed;
        c.activation.min_activation = 0.0;
        c.insertion.trajectory = vec![[0.0, 0.0], [0.2, dl * 1e-3]];
        let mut m = Muscle::new(&model, &c).unwrap();
        for _ in 0..350 {
            m.step().unwrap();
        }
        let p = m.tension();
        let lp = m
            .state()
            .fibres
            .iter()
            .enumerate()
            .map(|(i, f)| f.length / m.fibre_model(i).params().optimal_length)
            .sum::<f64>()
            / m.fibre_count() as f64;
        pl.push((dl, lp));
        m.set_excitation(1.0);
        for _ in 0..350 {
            m.step().unwrap();
        }
        let t = m.tension();
        let la = m
            .state()
            .fibres
            .iter()
            .enumerate()
            .map(|(i, f)| f.length / m.fibre_model(i).params().optimal_length)
            .sum::<f64>()
            / m.fibre_count() as f64;
        println!("{dl:+5.1} {p:8.1} {t:8.1} {:8.1} {lp:.3} {la:.3}", t - p);
    }
    let lopt = (0..m.fibre_count())
        .map(|i| m.fibre_model(i).params().optimal_length)
        .sum::<f64>()
        / m.fibre_count() as f64;
    println!(
        "fibre excursion (passive, -5..+5 mm): {:.3} mm/mm",
        (pl[3].1 - pl[1].1) * lopt / 10e-3
    );
    println!("probe took {:.1} s", t0.elapsed().as_secs_f64());
}
