//! Names into the renderers: arbitrary text (cut to the loader's name limit) as the name of
//! the scenario, an agent, an obstacle, a forbidden zone and a sensor, then the SVG and HTML
//! figures of a straight-line plan. Either the loader refuses the name with one message, or
//! both figures come out whole (the SVG closed and the name escaped in it, the page's script
//! not cut short by a `</script` in a name), never a
//! panic or a hang (a zone name of a million characters made the PNG figure run for minutes).
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let name: String = text
        .chars()
        .take(coplan::scenario::MAX_NAME_CHARS)
        .collect();
    let mut doc = toml::Table::new();
    let table = |pairs: Vec<(&str, toml::Value)>| {
        toml::Value::Table(pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
    };
    let point = |x: f64, y: f64| toml::Value::Array(vec![x.into(), y.into()]);
    let square = |x: f64, y: f64| {
        toml::Value::Array(vec![
            point(x, y),
            point(x + 1.0, y),
            point(x + 1.0, y + 1.0),
            point(x, y + 1.0),
        ])
    };
    doc.insert("name".into(), name.clone().into());
    doc.insert(
        "time".into(),
        table(vec![("horizon", 4.0.into()), ("steps", 4.into())]),
    );
    doc.insert("motion".into(), table(vec![("vmax", 2.0.into())]));
    doc.insert(
        "world".into(),
        table(vec![
            (
                "boundary",
                toml::Value::Array(vec![
                    point(0.0, 0.0),
                    point(6.0, 0.0),
                    point(6.0, 6.0),
                    point(0.0, 6.0),
                ]),
            ),
            (
                "obstacles",
                toml::Value::Array(vec![table(vec![
                    ("name", format!("{name} (rock)").into()),
                    ("polygon", square(3.0, 3.0)),
                ])]),
            ),
            (
                "forbidden",
                toml::Value::Array(vec![table(vec![
                    ("name", format!("{name} (zone)").into()),
                    ("polygon", square(4.5, 0.5)),
                ])]),
            ),
        ]),
    );
    doc.insert(
        "agents".into(),
        toml::Value::Array(vec![table(vec![
            ("name", name.clone().into()),
            ("start", point(0.5, 0.5)),
            ("goal", point(0.5, 5.5)),
        ])]),
    );
    doc.insert(
        "sensors".into(),
        toml::Value::Array(vec![table(vec![
            ("name", format!("{name} (camera)").into()),
            ("position", point(1.0, 3.0)),
            ("radius", 1.0.into()),
            ("window", toml::Value::Array(vec![1.0.into(), 3.0.into()])),
        ])]),
    );
    let source = toml::to_string(&doc).expect("a table serializes");
    let Ok(s) = coplan::scenario::Scenario::from_str(&source, "fuzz.toml", false) else {
        return; // a name the loader refuses (too long with its suffix, a duplicate, ...)
    };
    let points: Vec<serde_json::Value> = (0..=s.steps)
        .map(|j| serde_json::json!([0.5, 0.5 + 5.0 * j as f64 / s.steps as f64]))
        .collect();
    let plan_text = serde_json::json!({
        "format": "coplan-plan/1",
        "agents": [{"name": s.agents[0].name, "trajectory": points}],
    })
    .to_string();
    let plan = coplan::plan::PlanFile::parse(&plan_text, "fuzz.json", &s).expect("a valid plan");
    let svg = coplan::render::figure(&s, &plan.file, &[], "svg").expect("an SVG");
    let svg = String::from_utf8(svg).expect("UTF-8");
    assert!(svg.trim_end().ends_with("</svg>"), "the SVG is whole");
    let html = coplan::render::figure(&s, &plan.file, &[], "html").expect("a page");
    let html = String::from_utf8(html).expect("UTF-8");
    if name.contains('<') {
        assert!(!svg.contains(&name), "the name is escaped in the SVG");
    }
    // in the page the names live in a script's JSON: only `</script` could end it early
    let closing = html.to_ascii_lowercase().matches("</script").count();
    assert_eq!(
        closing, 1,
        "the page's one script is not cut short by a name"
    );
    RENDERED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
}

/// How many inputs reached the figures (the replay test checks that some do).
pub static RENDERED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
