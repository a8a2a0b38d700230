//! The scenario loader and validator on arbitrary text, as TOML and as JSON: an error or a
//! scenario, never a panic; a loaded scenario passes the loader's own invariants.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for json in [false, true] {
        match coplan::scenario::Scenario::from_str(text, "fuzz", json) {
            Ok(s) => {
                assert!(s.dt > 0.0 && s.dt.is_finite());
                assert!(s.steps >= 1 && !s.agents.is_empty());
                for a in &s.agents {
                    assert!(s.boundary.contains(&a.start) && s.boundary.contains(&a.goal));
                }
            }
            Err(e) => {
                // one line, always
                assert!(!e.to_string().contains('\n'), "{e}");
            }
        }
    }
}
