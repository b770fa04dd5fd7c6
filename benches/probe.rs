//! The measuring side of `benches/node_latency.sh`, in Rust so that the probe is never what
//! saturates: publishes /joint_states (the five-link robot's actuated joints, stamped with the
//! send time) at a fixed rate from one thread, receives TOPIC on another, and prints one JSON
//! line: messages sent and received, achieved send rate, latency (receive − send) p50/p99/max,
//! and the target process's CPU time per message and resident memory (sampled every
//! --rss-every messages, with the CPU time per message of each such window, to see that both
//! stay flat).
//! usage: cargo bench --bench probe -- TOPIC PID --rate HZ --count N [--warmup S] [--rss-every K]
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures::FutureExt;
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions};

use loopdyn::node::messages::{Header, JointState, Time};
use loopdyn::node::ros::{context_from_env, qos};

fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

fn proc_cpu_s(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let f: Vec<&str> = s
        .rsplit_once(')')
        .map_or("", |x| x.1)
        .split_whitespace()
        .collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn proc_rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// Sample `k` of the stream, stamped `stamp_ns`.
fn state(k: usize, rate: f64, stamp_ns: i64) -> JointState {
    let t = k as f64 / rate;
    JointState {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        name: ["joint1", "joint2", "joint4"].map(String::from).to_vec(),
        position: vec![
            0.3 * t.sin(),
            1.2 + 0.4 * (1.3 * t).sin(),
            0.2 * (0.7 * t).cos(),
        ],
        velocity: vec![
            0.3 * t.cos(),
            0.52 * (1.3 * t).cos(),
            -0.14 * (0.7 * t).sin(),
        ],
        effort: vec![],
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let opt = |name: &str, default: f64| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1)?.parse().ok())
            .unwrap_or(default)
    };
    let (topic, pid) = (args[0].clone(), args[1].parse::<u32>().expect("PID"));
    let (rate, count) = (opt("--rate", 1000.0), opt("--count", 5000.0) as usize);
    let rss_every = opt("--rss-every", count as f64) as usize;

    let context = context_from_env().unwrap();
    let mut node = context
        .new_node(
            NodeName::new("/", "latency_probe").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let ty = || MessageTypeName::new("sensor_msgs", "JointState");
    let js = node
        .create_topic(
            &Name::parse("/joint_states").unwrap(),
            ty(),
            &qos(true, 1000, false),
        )
        .unwrap();
    let publisher = node.create_publisher::<JointState>(&js, None).unwrap();
    let out = node
        .create_topic(&Name::parse(&topic).unwrap(), ty(), &qos(true, 1000, false))
        .unwrap();
    let sub = node.create_subscription::<JointState>(&out, None).unwrap();

    // Receive side: (stamp, receive time) pairs, on its own thread with the node's spinner.
    let received: Arc<Mutex<Vec<(i64, i64)>>> =
        Arc::new(Mutex::new(Vec::with_capacity(count + 1000)));
    let (stop_tx, stop_rx) = smol::channel::bounded::<()>(1);
    let rx_log = received.clone();
    let receiver = std::thread::spawn(move || {
        let executor = smol::LocalExecutor::new();
        executor.spawn(node.spinner().unwrap().spin()).detach();
        smol::block_on(executor.run(async {
            loop {
                futures::select! {
                    m = sub.async_take().fuse() => if let Ok((msg, _)) = m {
                        let t = now_ns();
                        rx_log.lock().unwrap().push((msg.header.stamp.nanos(), t));
                    },
                    _ = stop_rx.recv().fuse() => break,
                }
            }
        }));
    });

    // Warm up until the target answers (RustDDS matches ~1 s after discovery), then run at the
    // full rate for --warmup seconds before measuring, with no pause in between: a pause would
    // be a gap in the stream, whose next sample only primes the node's estimator.
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut k = 0;
    while received.lock().unwrap().is_empty() && Instant::now() < deadline {
        let _ = publisher.publish(state(k, rate, now_ns()));
        k += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    let warmup = (opt("--warmup", 1.0) * rate) as usize;
    let mut sent = Vec::with_capacity(count);
    let mut rss = Vec::new();
    // CPU time per message (µs) of the target in each window of --rss-every messages.
    let mut cpu_windows = Vec::new();
    let mut cpu_mark = 0.0;
    let (mut cpu0, mut rss0) = (0.0, 0);
    let mut start = Instant::now();
    let mut start_ns = now_ns();
    for i in 0..warmup + count {
        if i == warmup {
            received.lock().unwrap().clear();
            (cpu0, rss0) = (proc_cpu_s(pid), proc_rss_kib(pid));
            cpu_mark = cpu0;
            rss.push(rss0);
            start = Instant::now();
            start_ns = now_ns();
        }
        let due = start + Duration::from_secs_f64(i.saturating_sub(warmup) as f64 / rate);
        let now = Instant::now();
        if i >= warmup && due > now {
            std::thread::sleep(due - now);
        } else if i < warmup {
            std::thread::sleep(Duration::from_secs_f64(1.0 / rate));
        }
        // Stamped as a driver stamps: at the sample's time on a regular grid, even when the
        // send is late and the next one follows at once (stamps of back-to-back sends would be
        // closer than the node's minimum step and rejected). Latency counts from the send.
        let stamp = if i >= warmup {
            start_ns + ((i - warmup) as f64 * 1e9 / rate) as i64
        } else {
            now_ns()
        };
        let m = state(k + i, rate, stamp);
        if i >= warmup {
            sent.push((stamp, now_ns()));
        }
        let _ = publisher.publish(m);
        let done = i + 1 - warmup.min(i + 1);
        if i >= warmup && done.is_multiple_of(rss_every) && done < count {
            rss.push(proc_rss_kib(pid));
            let cpu = proc_cpu_s(pid);
            cpu_windows.push(((cpu - cpu_mark) / rss_every as f64 * 1e7).round() / 10.0);
            cpu_mark = cpu;
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_secs(1));
    let (cpu1, rss1) = (proc_cpu_s(pid), proc_rss_kib(pid));
    rss.push(rss1);
    let _ = stop_tx.try_send(());
    let _ = receiver.join();

    let got: HashMap<i64, i64> = received.lock().unwrap().iter().copied().collect();
    let mut lat: Vec<f64> = sent
        .iter()
        .filter_map(|(stamp, send)| got.get(stamp).map(|r| (r - send) as f64 / 1e3))
        .collect();
    lat.sort_by(f64::total_cmp);
    let q = |p: f64| {
        lat.get(((lat.len().max(1) - 1) as f64 * p) as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    let rss_min = rss.iter().min().copied().unwrap_or(0);
    let rss_max = rss.iter().max().copied().unwrap_or(0);
    println!(
        "{{\"topic\": \"{topic}\", \"rate\": {rate}, \"achieved_rate\": {:.0}, \"sent\": {}, \"received\": {}, \"lost\": {}, \"p50_us\": {:.0}, \"p99_us\": {:.0}, \"max_us\": {:.0}, \"cpu_us_per_msg\": {:.1}, \"rss_kib_start\": {rss0}, \"rss_kib_end\": {rss1}, \"rss_kib_min\": {rss_min}, \"rss_kib_max\": {rss_max}, \"rss_kib\": {rss:?}, \"cpu_us_per_msg_windows\": {cpu_windows:?}}}",
        count as f64 / elapsed,
        sent.len(),
        lat.len(),
        sent.len() - lat.len(),
        q(0.5),
        q(0.99),
        lat.last().copied().unwrap_or(f64::NAN),
        (cpu1 - cpu0) / count as f64 * 1e6,
    );
}
