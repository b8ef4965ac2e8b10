//! Shared-memory frame benchmarks (bundled soleus frames).
//!
//! * `shm/publish_soleus`: one `ShmPublisher::publish` (a consumer drains) → max publish rate.
//! * `shm/publish_receive_soleus`: publish + receive + copy into a `MuscleState`.
//! * then, outside criterion, a 1 kHz run with a consumer thread woken by the
//!   event service: publish→receive latency p50/p99, and a flat-out run with a
//!   consumer: maximum frame rate delivered without loss.
//!
//! `cargo bench --bench shm` (needs `[[bench]] name = "shm" harness = false`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use myolattice::mechanics::{Muscle, MuscleState};
use myolattice::shm::{remove_iceoryx_files, ShmConfig, ShmLayout, ShmPublisher, ShmSubscriber};

fn sandbox(tag: &str) -> ShmConfig {
    let id = format!("myob{}{tag}_", std::process::id());
    let mut c = ShmConfig::new(format!("/bench/{tag}/shm_state"));
    c.prefix = Some(id.clone());
    c.root_path = Some(std::env::temp_dir().join(format!("{id}iox2")));
    c.subscriber_buffer = 64;
    c
}

fn soleus_state() -> (MuscleState, ShmLayout) {
    let mut m = Muscle::bundled_soleus();
    m.set_excitation(0.3);
    for _ in 0..5 {
        let _ = m.step();
    }
    (m.state().clone(), ShmLayout::for_muscle(&m))
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

fn bench_publish(c: &mut Criterion) {
    let (state, layout) = soleus_state();
    eprintln!("soleus frame: {layout}, {} bytes", layout.frame_bytes());
    let config = sandbox("pub");
    {
        let mut publisher = ShmPublisher::new(&config, &layout).unwrap();
        let mut sub = ShmSubscriber::new(&config, Some(&layout)).unwrap();
        let mut g = c.benchmark_group("shm");
        g.throughput(Throughput::Elements(1));
        g.bench_function("publish_soleus", |b| {
            let mut n = 0u32;
            b.iter(|| {
                publisher.publish(&state).unwrap();
                n += 1;
                if n % 32 == 0 {
                    while sub.receive().unwrap().is_some() {}
                }
            })
        });
        let mut out = MuscleState::default();
        g.bench_function("publish_receive_soleus", |b| {
            b.iter(|| {
                publisher.publish(&state).unwrap();
                let f = sub.receive().unwrap().unwrap();
                f.write_state(&mut out);
            })
        });
        g.finish();
    }
    remove_iceoryx_files(&config).unwrap();
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Publisher at `rate` Hz (0 = flat out) for `duration`, consumer thread woken by events.
/// Returns (published, received, sorted latencies in µs, elapsed s).
fn run(rate: f64, duration: Duration, tag: &str) -> (u64, u64, Vec<f64>, f64) {
    let (mut state, layout) = soleus_state();
    let config = sandbox(tag);
    let mut publisher = ShmPublisher::new(&config, &layout).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let (cfg2, stop2) = (config.clone(), stop.clone());
    let consumer = std::thread::spawn(move || {
        let mut sub = ShmSubscriber::new(&cfg2, Some(&layout)).unwrap();
        let mut lat = Vec::with_capacity(200_000);
        let mut received = 0u64;
        let mut out = MuscleState::default();
        while !stop2.load(Ordering::Relaxed) {
            if let Some(f) = sub.wait(Duration::from_millis(20)).unwrap() {
                let now = now_ns();
                f.write_state(&mut out);
                lat.push(now.saturating_sub(f.header().publish_time_ns) as f64 / 1e3);
                received += 1;
            }
        }
        while let Some(f) = sub.receive().unwrap() {
            f.write_state(&mut out);
            received += 1;
        }
        (received, lat)
    });
    while publisher.subscriber_count() < 1 {
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(50));
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed() < duration {
        state.time += 1e-3;
        state.step += 1;
        publisher.publish(&state).unwrap();
        n += 1;
        if rate > 0.0 {
            let next = start + Duration::from_secs_f64(n as f64 / rate);
            if let Some(d) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(50));
    stop.store(true, Ordering::Relaxed);
    let (received, mut lat) = consumer.join().unwrap();
    drop(publisher);
    remove_iceoryx_files(&config).unwrap();
    lat.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (n, received, lat, elapsed)
}

fn latency_report(_c: &mut Criterion) {
    let (n, received, lat, _) = run(1000.0, Duration::from_secs(5), "lat");
    let skip = lat.len() / 50; // first 2 %: warm-up
    let l = &lat[skip..];
    eprintln!(
        "shm 1 kHz soleus publish->receive latency (consumer thread, event wake-up): \
         p50 {:.1} us, p99 {:.1} us, max {:.1} us; {received}/{n} frames received",
        percentile(l, 0.5),
        percentile(l, 0.99),
        l[l.len() - 1]
    );
    let (n, received, lat, secs) = run(0.0, Duration::from_secs(2), "max");
    eprintln!(
        "shm flat-out soleus: published {:.0} frames/s, consumer received {:.0} frames/s ({received}/{n}), \
         latency p50 {:.1} us p99 {:.1} us",
        n as f64 / secs,
        received as f64 / secs,
        percentile(&lat, 0.5),
        percentile(&lat, 0.99)
    );
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_publish, latency_report
}
criterion_main!(benches);
