//! The committed baseline catches a result that got worse even where the pass criterion is far
//! away, and the shipped baseline matches what the suite produces.

use hitch_validation::baseline::{Baseline, Status};

fn out_dir(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("hitch_baseline_{tag}_{}", std::process::id()))
}

#[test]
fn a_hover_twice_as_good_in_the_baseline_makes_todays_hover_a_regression() {
    let dir = out_dir("worse");
    // Today's hover against the committed baseline: within tolerance.
    let shipped = Baseline::embedded().unwrap();
    let run = hitch_validation::run_all_with(&dir, Some("core.hover"), &shipped, |_| {}).unwrap();
    assert!(run.results[0].pass);
    assert!(!run.regressed(), "{:?}", hitch_validation::report::baseline_lines(&run.comparisons));
    // A baseline in which the hover error was half of today's: today's is twice as bad. The
    // criterion (5 mm) still holds at 0.4 mm, but the suite fails on the baseline.
    let mut better = shipped.clone();
    let m = better.cases.get_mut("core.hover").unwrap();
    let today = run.results[0].metrics.get("rms_pos_err_after_2s_m").unwrap();
    m.insert("rms_pos_err_after_2s_m".into(), 0.5 * today);
    let run = hitch_validation::run_all_with(&dir, Some("core.hover"), &better, |_| {}).unwrap();
    assert!(run.results[0].pass, "the criterion alone does not notice");
    assert!(run.regressed() && !run.pass());
    let c = run.comparisons.iter().find(|c| c.metric == "rms_pos_err_after_2s_m").unwrap();
    assert_eq!(c.status, Status::Worse);
    assert!((c.relative_change().unwrap() - 1.0).abs() < 1e-9);
    // A metric the baseline has but the run lost fails too.
    let mut extra = shipped.clone();
    extra.cases.get_mut("core.hover").unwrap().insert("swing_deg".into(), 1.0);
    let cmp = extra.compare(&run.results);
    assert!(cmp.iter().any(|c| c.metric == "swing_deg" && c.status == Status::Missing));
    // The summary names the tolerance and the case's details.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["regressed"], true);
    assert_eq!(summary["cases"][0]["details"]["scenario"], "hover");
    assert_eq!(summary["cases"][0]["details"]["file"]["seed"], 1);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_case_of_the_suite_has_a_committed_baseline() {
    let b = Baseline::embedded().unwrap();
    for c in hitch_validation::cases() {
        let m = b.cases.get(&c.id).unwrap_or_else(|| panic!("no baseline for {}", c.id));
        for crit in &c.criteria {
            assert!(
                m.contains_key(&crit.metric),
                "{}: criterion metric {} has no baseline",
                c.id,
                crit.metric
            );
        }
    }
}
