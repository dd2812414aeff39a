//! The monitor in process: rows fed through its observer as a master would, read back
//! through its HTTP server as a page would, over real TCP sockets.

use cosim::master::{Observed, Observer};
use cosim_monitor::{Monitor, MonitorOptions, MonitorSignals};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

fn signals() -> MonitorSignals {
    MonitorSignals {
        trial: "c.trial".into(),
        reference: "c.reference".into(),
        position: "p.position".into(),
        velocity: Some("p.velocity".into()),
        stimulation: Some("c.stimulation".into()),
        at_trial_end: vec!["c.identifiedK_B2".into()],
        step: 0.05,
        trials: Some(3),
        system: "test.toml".into(),
        ..MonitorSignals::default()
    }
}

fn start() -> (Monitor, cosim_monitor::LoopSide, Arc<AtomicUsize>) {
    start_with(signals())
}

fn start_with(signals: MonitorSignals) -> (Monitor, cosim_monitor::LoopSide, Arc<AtomicUsize>) {
    let stops = Arc::new(AtomicUsize::new(0));
    let counted = stops.clone();
    let (monitor, side) = Monitor::start(
        signals,
        &MonitorOptions {
            address: "127.0.0.1:0".parse().unwrap(),
            allow_remote: false,
        },
        Arc::new(move || {
            counted.fetch_add(1, Ordering::SeqCst);
        }),
    )
    .unwrap();
    (monitor, side, stops)
}

/// The page's event stream, opened with the monitor's token.
fn event_stream(monitor: &Monitor) -> BufReader<TcpStream> {
    let token = monitor.token().to_string();
    let mut s = TcpStream::connect(monitor.address()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET /events?token={token} HTTP/1.1\r\nHost: {}\r\n\r\n",
        monitor.address()
    )
    .unwrap();
    BufReader::new(s)
}

fn request(monitor: &Monitor, text: &str) -> (u16, String) {
    let mut s = TcpStream::connect(monitor.address()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.write_all(text.as_bytes()).unwrap();
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    let status = answer
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (status, answer)
}

fn get(monitor: &Monitor, path: &str, extra: &str) -> (u16, String) {
    let host = monitor.address();
    request(
        monitor,
        &format!("GET {path} HTTP/1.1\r\nHost: {host}\r\n{extra}\r\n"),
    )
}

/// The observed names of a master with the signals in another order than the page's.
fn names() -> Vec<String> {
    [
        "p.velocity",
        "c.trial",
        "p.position",
        "c.reference",
        "c.stimulation",
        "c.identifiedK_B2",
        "other",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// Point n of 3 trials of 10 points: (velocity, trial, position, reference, stimulation, K_B2, other).
fn point(n: u64) -> [f64; 7] {
    let t = n as f64 * 0.05;
    let trial = (n / 10) as f64;
    [
        t.cos(),
        trial,
        0.1 * t.sin() + 0.001 * trial,
        0.1 * t.sin(),
        0.3,
        7.0 + trial,
        99.0,
    ]
}

#[test]
fn every_request_without_the_token_is_refused_and_the_page_is_served_with_it() {
    let (monitor, _side, stops) = start();
    let token = monitor.token().to_string();
    for path in [
        "/",
        "/events",
        "/monitor.js",
        "/uPlot.iife.min.js",
        "/licenses",
    ] {
        assert_eq!(get(&monitor, path, "").0, 403, "{path}");
        assert_eq!(
            get(&monitor, &format!("{path}?token=0{}", &token[1..]), "").0,
            403,
            "{path}"
        );
    }
    let host = monitor.address();
    assert_eq!(
        request(
            &monitor,
            &format!("POST /stop HTTP/1.1\r\nHost: {host}\r\n\r\n")
        )
        .0,
        403
    );
    assert_eq!(stops.load(Ordering::SeqCst), 0, "no stop without the token");
    let (status, page) = get(&monitor, &format!("/?token={token}"), "");
    assert_eq!(status, 200);
    assert!(
        page.contains(&format!("content=\"{token}\"")),
        "the page carries its token"
    );
    assert!(page.contains("Content-Security-Policy: default-src 'self'"));
    assert!(
        !page.to_ascii_lowercase().contains("access-control-allow"),
        "no CORS header"
    );
    let (status, js) = get(&monitor, &format!("/uPlot.iife.min.js?token={token}"), "");
    assert_eq!(status, 200);
    assert!(js.contains("uPlot"), "uPlot is served from the binary");
    let (_, licence) = get(&monitor, &format!("/licenses?token={token}"), "");
    assert!(
        licence.contains("MIT License") || licence.contains("The MIT License"),
        "{licence}"
    );
    // the token as a header does too
    assert_eq!(
        get(
            &monitor,
            "/monitor.css",
            &format!("X-Monitor-Token: {token}\r\n")
        )
        .0,
        200
    );
    assert_eq!(get(&monitor, &format!("/nothing?token={token}"), "").0, 404);
    monitor.close("completed", "done", Duration::ZERO);
}

#[test]
fn a_stop_from_any_origin_stops_and_nothing_else_crosses_origins() {
    let (monitor, _side, stops) = start();
    let token = monitor.token().to_string();
    let host = monitor.address();
    let evil = "Origin: http://evil.example\r\n";
    assert_eq!(get(&monitor, &format!("/?token={token}"), evil).0, 403);
    assert_eq!(
        get(&monitor, &format!("/events?token={token}"), evil).0,
        403
    );
    assert_eq!(
        get(
            &monitor,
            &format!("/?token={token}"),
            "Sec-Fetch-Site: cross-site\r\n"
        )
        .0,
        403
    );
    assert_eq!(
        get(
            &monitor,
            &format!("/?token={token}"),
            &format!("Origin: http://{host}\r\n")
        )
        .0,
        200
    );
    let (status, _) = request(
        &monitor,
        &format!("POST /stop?token={token} HTTP/1.1\r\nHost: {host}\r\n{evil}\r\n"),
    );
    assert_eq!(status, 200);
    assert_eq!(stops.load(Ordering::SeqCst), 1);
    // a GET does not stop (a link or an image cannot)
    assert_eq!(get(&monitor, &format!("/stop?token={token}"), "").0, 405);
    assert_eq!(stops.load(Ordering::SeqCst), 1);
    monitor.close("stopped", "stopped by the operator (page)", Duration::ZERO);
}

#[test]
fn malformed_oversized_and_half_open_requests_are_bounded_and_a_stop_still_gets_through() {
    let (monitor, _side, stops) = start();
    let token = monitor.token().to_string();
    let host = monitor.address();
    assert_eq!(request(&monitor, "\x16\x03\x01 not http\r\n\r\n").0, 400);
    let big = "X-Long: ".to_string() + &"a".repeat(10_000) + "\r\n";
    assert_eq!(
        request(&monitor, &format!("GET / HTTP/1.1\r\n{big}\r\n")).0,
        431
    );
    let many: String = (0..40).map(|i| format!("X-{i}: 1\r\n")).collect();
    assert_eq!(
        request(&monitor, &format!("GET / HTTP/1.1\r\n{many}\r\n")).0,
        400
    );
    assert_eq!(
        request(
            &monitor,
            &format!(
                "POST /stop?token={token} HTTP/1.1\r\nHost: {host}\r\nContent-Length: 100\r\n\r\n"
            )
        )
        .0,
        413
    );
    // twice as many half-open connections as the server serves at once
    let idle: Vec<TcpStream> = (0..2 * cosim_monitor::http::MAX_CONNECTIONS)
        .map(|_| {
            let mut s = TcpStream::connect(host).unwrap();
            s.write_all(b"GET / HT").unwrap();
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(100));
    let began = Instant::now();
    let (status, _) = request(
        &monitor,
        &format!("POST /stop?token={token} HTTP/1.1\r\nHost: {host}\r\n\r\n"),
    );
    assert_eq!(status, 200, "the stop is served at capacity");
    assert_eq!(stops.load(Ordering::SeqCst), 1);
    assert!(
        began.elapsed() < Duration::from_secs(1),
        "{:?}",
        began.elapsed()
    );
    // anything else at capacity is refused at once
    assert_eq!(get(&monitor, &format!("/?token={token}"), "").0, 503);
    drop(idle);
    monitor.close("stopped", "stopped", Duration::ZERO);
}

/// Read Server-Sent Events' data lines until `done` says so (or 10 s).
fn read_events(
    reader: &mut BufReader<TcpStream>,
    mut done: impl FnMut(&serde_json::Value) -> bool,
) -> Vec<serde_json::Value> {
    let mut events = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut line = String::new();
    while Instant::now() < deadline {
        line.clear();
        if reader.read_line(&mut line).unwrap_or(0) == 0 {
            break;
        }
        if let Some(data) = line.strip_prefix("data: ") {
            let v: serde_json::Value = serde_json::from_str(data.trim()).unwrap();
            let stop = done(&v);
            events.push(v);
            if stop {
                break;
            }
        }
    }
    events
}

#[test]
fn the_stream_carries_every_point_and_each_trials_rmse_as_computed_from_the_points() {
    let (monitor, mut side, _) = start();
    let mut reader = event_stream(&monitor);
    // the snapshot comes first, with the layout
    let first = read_events(&mut reader, |_| true);
    assert_eq!(first[0]["type"], "snapshot");
    assert_eq!(first[0]["layout"]["position"], "p.position");
    // a master's 31 points: three trials of 10 and the point that opens a fourth
    let names = names();
    let positions: Vec<usize> = (0..names.len()).collect();
    side.feed.start(&names, 31);
    for n in 0..31 {
        let values = point(n);
        side.feed
            .observe(n, n as f64 * 0.05, Observed::new(&values, &positions));
        let timing = cosim::realtime::PointTiming {
            point: n,
            deadline: n as f64 * 0.05,
            lateness: 1e-5 * n as f64,
            compute: 1e-4,
        };
        (side.tap)(&timing, n == 7);
    }
    side.feed.finish();
    let mut received = 0;
    let events = read_events(&mut reader, |e| {
        if e["type"] == "points" {
            received += e["points"].as_array().unwrap().len();
        }
        received == 31
    });
    let bars: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["type"] == "trial")
        .map(|e| &e["bar"])
        .collect();
    assert_eq!(bars.len(), 3, "three whole trials");
    for (k, bar) in bars.iter().enumerate() {
        // the RMSE by hand from the same points
        let sum: f64 = (10 * k as u64..10 * k as u64 + 10)
            .map(|n| {
                let p = point(n);
                (p[3] - p[2]).powi(2)
            })
            .sum();
        let rmse = (sum / 10.0).sqrt();
        let got = bar["rmse"].as_f64().unwrap();
        assert!(
            (got - rmse).abs() <= 1e-15,
            "trial {}: {got} against {rmse}",
            k + 1
        );
        assert_eq!(bar["trial"], k + 1);
        // the value at the trial's end is the first point after it
        assert_eq!(bar["atTrialEnd"]["c.identifiedK_B2"], 7.0 + (k + 1) as f64);
    }
    let last = events.iter().rev().find(|e| e["type"] == "points").unwrap();
    let status = &last["status"];
    assert_eq!(status["overruns"], 1);
    assert!((status["latenessMax"].as_f64().unwrap() - 30e-5).abs() < 1e-12);
    assert_eq!(status["points"], 31);
    assert_eq!(status["lostAtTheLoop"], 0);
    // the point's values in the page's order: trial, time, time in trial, reference,
    // position, velocity, stimulation
    let p = &last["points"].as_array().unwrap().last().unwrap();
    let v = point(30);
    assert_eq!(p[0], 3.0);
    assert_eq!(p[3].as_f64().unwrap(), v[3]);
    assert_eq!(p[4].as_f64().unwrap(), v[2]);
    assert_eq!(p[5].as_f64().unwrap(), v[0]);
    assert_eq!(p[6].as_f64().unwrap(), v[4]);
    monitor.close("completed", "the run finished", Duration::from_millis(200));
    let end = read_events(&mut reader, |e| e["type"] == "end");
    assert_eq!(end.last().unwrap()["how"], "completed");
}

#[test]
fn a_full_ring_loses_points_and_counts_them_without_blocking_the_loop() {
    let (monitor, mut side, _) = start();
    let names = names();
    let positions: Vec<usize> = (0..names.len()).collect();
    side.feed.start(&names, 1_000_000);
    // the hub's thread drains the ring every 50 ms: 100,000 points pushed at once
    // overflow it (2,048 places); every push returns at once
    let began = Instant::now();
    let mut slowest = Duration::ZERO;
    for n in 0..100_000u64 {
        let values = point(n % 30);
        let t = Instant::now();
        side.feed
            .observe(n, n as f64 * 0.05, Observed::new(&values, &positions));
        slowest = slowest.max(t.elapsed());
    }
    let pushed = began.elapsed();
    std::thread::sleep(Duration::from_millis(200));
    let token = monitor.token().to_string();
    // said in the status of the next snapshot
    let mut s = TcpStream::connect(monitor.address()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(
        s,
        "GET /events?token={token} HTTP/1.1\r\nHost: {}\r\n\r\n",
        monitor.address()
    )
    .unwrap();
    let mut reader = BufReader::new(s);
    let snapshot = read_events(&mut reader, |_| true);
    let lost = snapshot[0]["status"]["lostAtTheLoop"].as_u64().unwrap();
    assert!(lost > 0 && lost < 100_000, "{lost}");
    eprintln!("100,000 pushes in {pushed:?}, the slowest {slowest:?}; {lost} lost");
    monitor.close("completed", "done", Duration::ZERO);
}

/// With a rest signal ([metrics] rest), a trial's bar leaves the rest's points out of its
/// RMSE, as trials.json does: here the last 3 of each trial's 10 points rest, with an
/// error of 1 m that would dominate every bar.
#[test]
fn a_trials_rmse_leaves_out_the_points_of_its_rest() {
    let (monitor, mut side, _) = start_with(MonitorSignals {
        rest: Some("c.resting".into()),
        ..signals()
    });
    let mut reader = event_stream(&monitor);
    read_events(&mut reader, |_| true);
    let mut names = names();
    names.push("c.resting".into());
    let positions: Vec<usize> = (0..names.len()).collect();
    let resting = |n: u64| n % 10 >= 7;
    let values = |n: u64| {
        let mut v = point(n).to_vec();
        if resting(n) {
            v[2] = v[3] + 1.0;
        }
        v.push(if resting(n) { 1.0 } else { 0.0 });
        v
    };
    side.feed.start(&names, 31);
    for n in 0..31 {
        let v = values(n);
        side.feed
            .observe(n, n as f64 * 0.05, Observed::new(&v, &positions));
    }
    side.feed.finish();
    let events = read_events(&mut reader, |e| {
        e["type"] == "trial" && e["bar"]["trial"] == 3
    });
    let bars: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["type"] == "trial")
        .map(|e| &e["bar"])
        .collect();
    assert_eq!(bars.len(), 3);
    for (k, bar) in bars.iter().enumerate() {
        let trial = 10 * k as u64..10 * k as u64 + 7;
        let sum: f64 = trial.map(|n| (values(n)[3] - values(n)[2]).powi(2)).sum();
        let rmse = (sum / 7.0).sqrt();
        let got = bar["rmse"].as_f64().unwrap();
        assert!(
            (got - rmse).abs() <= 1e-15,
            "trial {}: {got} against {rmse}",
            k + 1
        );
        assert_eq!(bar["samples"], 7);
    }
    monitor.close("completed", "the run finished", Duration::from_millis(200));
}
