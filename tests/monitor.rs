//! The runtime monitor: honest report streams of planted and planned plans raise no alarm; one
//! dropped sighting raises the missed-observation alarm naming the agent and the entry; a
//! sighting moved off the plan raises the deviation alarm, and an agent that left for a zone
//! between two sightings the reachability alarm; hostile streams are refused with the line and
//! the field; a live stream through a pipe gets its alarm before the stream ends.

use coplan::monitor::{
    check_header, honest_reports, parse_sighting, AlarmKind, Monitor, Observer, Sighting,
};
use coplan::plan::{LoadedPlan, PlanFile};
use coplan::scenario::Scenario;
use std::io::{BufRead, Write};
use std::process::{Command, Stdio};

/// Every alarm of a report stream (`text`, header first) replayed through a monitor.
fn replay(s: &Scenario, plan: &LoadedPlan, text: &str) -> Vec<coplan::monitor::Alarm> {
    let mut m = Monitor::new(s, Some(&plan.trajectories), None);
    let mut lines = text.lines();
    check_header(lines.next().expect("a header"), s).expect("the header");
    let mut alarms = Vec::new();
    let mut last = 0.0;
    for (i, line) in lines.enumerate() {
        let sighting = parse_sighting(line, i + 2, s).expect("a row");
        last = sighting.t;
        alarms.extend(m.report(&sighting).expect("in order"));
    }
    alarms.extend(m.finish(last.max(s.steps as f64 * s.dt)));
    alarms
}

fn generated(family: coplan::generate::Family, seed: u64) -> (Scenario, LoadedPlan) {
    let g = coplan::generate::generate(family, seed);
    let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
    let plan = PlanFile::parse(&g.planted_plan_json(s.dt), "planted.json", &s).unwrap();
    (s, plan)
}

/// 50 generated scenarios (every family) whose planted plan the verifier calls secure: the
/// honest stream raises nothing, and dropping an observer's sightings of an agent raises the
/// missed alarm for that agent, naming the entry and the observer.
#[test]
fn honest_streams_raise_nothing_and_a_dropped_sighting_is_missed() {
    let mut replayed = 0;
    let mut dropped = 0;
    'cases: for seed in 0..8 {
        for family in coplan::generate::Family::ALL {
            if replayed == 50 {
                break 'cases;
            }
            let (s, plan) = generated(family, seed);
            let report = coplan::verify::audit(&s, &plan, 1e-4);
            if !(report.secure() && report.constraints_ok()) {
                continue;
            }
            let text = honest_reports(&s, &plan);
            let alarms = replay(&s, &plan, &text);
            assert!(alarms.is_empty(), "{family:?} {seed}: {alarms:?}");
            replayed += 1;
            // drop the first row of a scheduled co-observation (an agent observer)
            let lines: Vec<&str> = text.lines().collect();
            let Some(k) = (1..lines.len()).find(|&k| {
                let f: Vec<&str> = lines[k].split(',').collect();
                s.agents.iter().any(|a| a.name == f[1])
            }) else {
                continue;
            };
            // every sighting of that agent by that observer dropped (a second sighting in the
            // same window would still confirm it)
            let f: Vec<&str> = lines[k].split(',').collect();
            let fewer: Vec<&str> = lines
                .iter()
                .copied()
                .filter(|l| {
                    let g: Vec<&str> = l.split(',').collect();
                    !(g.len() > 2 && g[1] == f[1] && g[2] == f[2])
                })
                .collect();
            let alarms = replay(&s, &plan, &(fewer.join("\n") + "\n"));
            let named = alarms.iter().any(|a| {
                s.agents[a.agent].name == f[2]
                    && matches!(&a.kind, AlarmKind::Missed { observer, entry, .. }
                        if observer == f[1] && entry.contains(f[1]) && entry.contains(f[2]))
            });
            assert!(named, "{family:?} {seed}: dropped {}: {alarms:?}", lines[k]);
            dropped += 1;
            // the same sighting moved 2 m: the deviation alarm names the agent
            let mut moved: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            let mut g: Vec<String> = lines[k].split(',').map(str::to_string).collect();
            g[3] = (g[3].parse::<f64>().unwrap() + 2.0).to_string();
            moved[k] = g.join(",");
            let mut m = Monitor::new(&s, Some(&plan.trajectories), Some(0.5));
            let mut deviations = Vec::new();
            for (i, line) in moved.iter().enumerate().skip(1) {
                let sighting = parse_sighting(line, i + 1, &s).unwrap();
                for a in m.report(&sighting).unwrap() {
                    if matches!(a.kind, AlarmKind::Deviation { .. }) {
                        deviations.push(s.agents[a.agent].name.clone());
                    }
                }
            }
            assert_eq!(deviations, vec![f[2].to_string()], "{family:?} {seed}");
        }
    }
    assert_eq!(replayed, 50, "50 secure planted plans replayed");
    assert!(dropped >= 30, "{dropped} dropped sightings");
}

/// The plans coplan makes of the bundled scenarios replay without an alarm.
#[test]
fn planned_bundled_scenarios_replay_without_alarm() {
    for name in [
        "paper.toml",
        "paper_unscheduled.toml",
        "warehouse_waypoints.toml",
        "drones3d.toml",
        "ten_agents.toml",
        "hospital_unscheduled.toml",
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(name);
        let mut s = Scenario::from_file(&path).unwrap();
        // an unscheduled scenario: the grid planner's schedule, as `coplan plan` and
        // `coplan monitor` use it
        coplan::pipeline::schedule_if_needed(&mut s);
        let settings = coplan::solve::Settings::for_scenario(&s);
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        let (file, report) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
        assert!(report.secure(), "{name}");
        let plan = PlanFile::parse(&file.to_json(), "plan.json", &s).unwrap();
        let alarms = replay(&s, &plan, &honest_reports(&s, &plan));
        assert!(alarms.is_empty(), "{name}: {alarms:?}");
    }
}

/// A robot that leaves its plan for a zone right after an observation and is back for the next
/// one: the reachability alarm names the zone and the interval at the second sighting; a
/// sighting moved off the plan raises the deviation alarm with `deviation` set.
#[test]
fn an_attack_between_sightings_and_a_moved_sighting_raise_alarms() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = Scenario::from_file(&path).unwrap();
    let plan_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/paper-plan.json");
    let plan = PlanFile::load(&plan_path, &s).unwrap();
    let text = honest_reports(&s, &plan);
    assert!(replay(&s, &plan, &text).is_empty());
    // the agent is reported at the zone's edge: the interval into it is too long to be safe
    let zone = &s.forbidden[0];
    let inside = zone.zone.nearest_point(&s.agents[0].start);
    let mut m = Monitor::new(&s, Some(&plan.trajectories), Some(0.5));
    let observer = Observer::Agent(1);
    let t = 0.5 * s.steps as f64 * s.dt;
    let alarms = m
        .report(&Sighting {
            t,
            observer,
            agent: 0,
            position: inside,
        })
        .unwrap();
    assert!(
        alarms.iter().any(
            |a| matches!(&a.kind, AlarmKind::Reachable { zone: z, from, to, .. }
            if *z == zone.name && *from == 0.0 && *to == t)
        ),
        "{alarms:?}"
    );
    assert!(
        alarms
            .iter()
            .any(|a| matches!(a.kind, AlarmKind::Deviation { distance, .. } if distance > 0.5)),
        "{alarms:?}"
    );
    // every alarm gives the operator the time to each zone from the last confirmed sighting
    assert!(alarms
        .iter()
        .all(|a| a.earliest_reach.len() == s.forbidden.len()));
    // a robot's report of itself proves nothing
    let own = m
        .report(&Sighting {
            t: t + 1.0,
            observer: Observer::Agent(0),
            agent: 0,
            position: s.agents[0].start,
        })
        .unwrap();
    assert!(own.is_empty());
}

/// Hostile streams: each row refused with its line and field, never a panic.
#[test]
fn hostile_rows_are_refused_with_the_line_and_the_field() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = Scenario::from_file(&path).unwrap();
    assert!(check_header("t,observer,agent,x,y", &s).is_ok());
    assert!(check_header("time,who,agent,x,y", &s).is_err());
    for (row, field) in [
        ("NaN,r2,r1,0,0", "t"),
        ("inf,r2,r1,0,0", "t"),
        ("-1,r2,r1,0,0", "t"),
        ("1,r9,r1,0,0", "observer"),
        ("1,sensor:7,r1,0,0", "observer"),
        ("1,r2,nobody,0,0", "agent"),
        ("1,r2,r1,x,0", "x"),
        ("1,r2,r1,0,1e300", "y"),
        ("1,r2,r1,0", "-"),
        ("1,r2,r1,0,0,0", "-"),
        ("", "-"),
    ] {
        match parse_sighting(row, 7, &s) {
            Err(coplan::monitor::ReportError::Row { line, field: f, .. }) => {
                assert_eq!((line, f.as_str()), (7, field), "{row}")
            }
            other => panic!("{row}: {other:?}"),
        }
    }
    let mut m = Monitor::new(&s, None, None);
    let at = |t: f64| Sighting {
        t,
        observer: Observer::Agent(1),
        agent: 0,
        position: s.agents[0].start,
    };
    m.report(&at(3.0)).unwrap();
    assert!(m.report(&at(1.0)).is_err(), "out of time order");
    // a million rows in time order: linear (the windows settle in order of their ends)
    let mut m = Monitor::new(&s, None, None);
    for k in 0..1_000_000 {
        m.report(&at(1e-5 * k as f64)).unwrap();
    }
}

/// `coplan monitor` on a live pipe: the missed observation's alarm is printed while the stream
/// is still open, and the run ends with exit status 3.
#[test]
fn a_live_stream_gets_its_alarm_before_it_ends() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args([
            "monitor",
            root.join("scenarios/paper.toml").to_str().unwrap(),
            root.join("docs/paper-plan.json").to_str().unwrap(),
            "-",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    // no sightings up to t = 15: the co-observation window of r1 and r2 ends unconfirmed
    writeln!(stdin, "t,observer,agent,x,y").unwrap();
    writeln!(stdin, "15,sensor:0,r3,5.7,0.9").unwrap();
    stdin.flush().unwrap();
    // the sensor's window (r3, ends at 4 s) and the meeting's (ends at 8 s) were both missed
    let mut lines = Vec::new();
    for _ in 0..2 {
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        assert!(line.starts_with("ALARM"), "{line}");
        lines.push(line);
    }
    assert!(lines.iter().any(|l| l.contains("schedule[0]")), "{lines:?}");
    drop(stdin); // the stream ends after the alarm was read
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(3));
}
