//! `hitch run` tells completed, diverged and bad input apart by its exit status (0, 1, 2).

use std::process::Command;

fn hitch(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hitch")).args(args).output().expect("hitch runs");
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap_or(-1), text)
}

fn scenario(tag: &str, body: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("hitch_exit_{tag}_{}.toml", std::process::id()));
    std::fs::write(&p, body).unwrap();
    p
}

const BASE: &str = "name = \"x\"\nduration = 0.5\n[vehicle]\npreset = \"generic_1kg\"\n[reference]\ntype = \"hover\"\nposition = [0.0, 0.0, 1.0]\n";

#[test]
fn completed_diverged_and_bad_input_have_their_own_exit_status() {
    let ok = scenario("ok", BASE);
    let (code, text) = hitch(&["run", ok.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("completed"), "{text}");

    // Starting at 60 m/s is beyond the 50 m/s divergence limit: the run stops as diverged.
    let fast = scenario("fast", &format!("{BASE}[initial]\nvelocity = [60.0, 0.0, 0.0]\n"));
    let (code, text) = hitch(&["run", fast.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("diverged"), "{text}");

    let bad =
        scenario("bad", &BASE.replace("preset = \"generic_1kg\"", "preset = \"generic_1kg\"\nmass = -1.0"));
    let (code, text) = hitch(&["run", bad.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("vehicle.mass"), "{text}");

    for p in [ok, fast, bad] {
        let _ = std::fs::remove_file(p);
    }
}

/// A tethered vehicle held 2 m out at 60° elevation on a still winch (`TetherParams::paper`:
/// its steady 5 N pull), as the matrix's `matrix.*.tether` cases fly it.
const TETHER: &str = "name = \"t\"\nduration = 0.5\n[plant]\nkind = \"tether\"\n[vehicle]\npreset = \"generic_1kg\"\n[tether]\n[tether.reference]\ntype = \"hold\"\nq = [2.0, 60.0, 0.0]\n";

#[test]
fn an_unknown_plant_kind_lists_the_registered_kinds_and_the_closest() {
    let p = scenario("kind", &format!("{BASE}[plant]\nkind = \"tehter\"\n"));
    let (code, text) = hitch(&["run", p.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 2, "{text}");
    for want in
        ["plant.kind", "\"tehter\"", "multirotor", "tether", "slung", "contact", "did you mean \"tether\""]
    {
        assert!(text.contains(want), "`{want}` missing from: {text}");
    }
    let _ = std::fs::remove_file(p);
}

#[test]
fn a_controller_the_plant_cannot_fly_names_the_missing_signals_and_the_controllers_that_fit() {
    let p = scenario("unfit", &format!("{BASE}[controller]\ntype = \"tether_dfl\"\n"));
    let (code, text) = hitch(&["run", p.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 2, "{text}");
    for want in [
        "\"tether_dfl\"",
        "multirotor",
        "tether_coordinates",
        "platform_feed",
        "\"se3\"",
        "\"cascade\"",
        "\"euler_pid\"",
    ] {
        assert!(text.contains(want), "`{want}` missing from: {text}");
    }
    // The load controllers need the slung load's signal, which the tether plant lacks.
    let p2 = scenario(
        "unfit2",
        &TETHER.replace("[tether]\n", "[controller]\ntype = \"load_geometric\"\n[tether]\n"),
    );
    let (code, text) = hitch(&["run", p2.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 2, "{text}");
    for want in ["\"load_geometric\"", "tether plant", "slung_load", "\"tether_dfl\"", "\"se3\""] {
        assert!(text.contains(want), "`{want}` missing from: {text}");
    }
    for f in [p, p2] {
        let _ = std::fs::remove_file(f);
    }
}

#[test]
fn an_unknown_field_in_a_family_section_is_named_with_its_line() {
    let p = scenario("field", &TETHER.replace("[tether]\n", "[tether]\nwinch_inertai = 0.2\n"));
    let (code, text) = hitch(&["run", p.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 2, "{text}");
    for want in ["winch_inertai", "unknown field", "line", "winch_inertia"] {
        assert!(text.contains(want), "`{want}` missing from: {text}");
    }
    // Another family's section is refused by its owner's name.
    let q = scenario("other", &format!("{BASE}[slung]\nload_mass = 0.2\n"));
    let (code, text) = hitch(&["run", q.to_str().unwrap(), "--no-log"]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("[slung]") && text.contains("plant.kind = \"slung\""), "{text}");
    for f in [p, q] {
        let _ = std::fs::remove_file(f);
    }
}

#[test]
fn list_shows_every_family_with_the_generic_controllers_that_fit_it() {
    let (code, text) = hitch(&["list"]);
    assert_eq!(code, 0, "{text}");
    let families = text.split("shipped scenarios").next().unwrap();
    for kind in ["multirotor", "tether", "slung", "contact", "cooperative"] {
        assert!(families.contains(&format!("  {kind} ")), "{kind} missing: {families}");
    }
    // Six generic stacks on the multirotor, tether, contact and cooperative plants; the slung
    // plant wires three of them its own way (on the load's raised reference).
    assert_eq!(families.matches("(generic").count(), 6 + 6 + 3 + 6 + 6, "{families}");
    assert!(families.contains("tether_dfl") && families.contains("parallel_force"), "{families}");
}

#[test]
fn a_campaign_killed_mid_run_resumes_to_the_rows_of_one_never_killed() {
    // SIGKILL (no chance to clean up) while rows are being written; `hitch campaign` again into
    // the same folder keeps the whole rows, drops a row cut short, flies the rest, and its
    // runs.csv is byte for byte the uninterrupted campaign's.
    let dir = std::env::temp_dir().join(format!("hitch_killed_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("killed.toml");
    std::fs::write(
        &file,
        "name = \"killed\"\nscenario = \"hover\"\nruns = 500\nseed = 3\nmetrics = [\"rms_pos_err_m\"]\n",
    )
    .unwrap();
    let (f, cut, whole) = (file.to_str().unwrap(), dir.join("cut"), dir.join("whole"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_hitch"))
        .args(["campaign", f, "--out", cut.to_str().unwrap(), "--threads", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let rows = cut.join("runs.csv");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&rows).map_or(0, |s| s.lines().count()) < 4 {
        assert!(t0.elapsed().as_secs() < 60, "no rows after a minute");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    assert!(child.try_wait().unwrap().is_none(), "the campaign ended before it could be killed");
    child.kill().unwrap();
    child.wait().unwrap();
    let at_kill = std::fs::read_to_string(&rows).unwrap().lines().count() - 1;
    assert!(at_kill < 500, "{at_kill} rows at the kill");
    let meta = std::fs::read_to_string(cut.join("campaign.json")).unwrap();
    assert!(meta.contains("\"complete\": false"), "{meta}");
    let (code, text) = hitch(&["campaign", f, "--out", cut.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(code, 0, "{text}");
    let (code, text) = hitch(&["campaign", f, "--out", whole.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(code, 0, "{text}");
    assert_eq!(std::fs::read(&rows).unwrap(), std::fs::read(whole.join("runs.csv")).unwrap());
    let meta: String = std::fs::read_to_string(cut.join("campaign.json")).unwrap();
    assert!(meta.contains("\"runs_finished\": 500") && meta.contains("\"complete\": true"), "{meta}");
    // Another campaign into that folder: refused (exit 2), naming the way out.
    let other = dir.join("other.toml");
    std::fs::write(&other, "name = \"other\"\nscenario = \"hover\"\nruns = 2\nseed = 3\n").unwrap();
    let (code, text) = hitch(&["campaign", other.to_str().unwrap(), "--out", cut.to_str().unwrap()]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("holds campaign \"killed\"") && text.contains("--overwrite"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A field of `/proc/<pid>/status` in KiB (`VmHWM`: the peak resident set).
#[cfg(target_os = "linux")]
fn status_kib(pid: u32, field: &str) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = s.lines().find(|l| l.starts_with(field)).unwrap_or_else(|| panic!("{field} in {s}"));
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[cfg(target_os = "linux")]
#[test]
fn campaigns_of_any_size_fly_in_flat_memory_and_stop_on_ctrl_c_within_a_second() {
    // 10^4 to 10^12 runs (the limit is 2^40): the run index is computed, never listed, so the
    // peak resident memory after a second of flying is the same for all of them, within a
    // bound of 8 MiB (a listed index would take 8 MB at 10^6 runs, 8 GB at 10^9 and abort at
    // 10^12). SIGINT then stops each within a second with exit 130, its rows and description
    // written and the rest counted missing.
    use std::time::{Duration, Instant};
    let dir = std::env::temp_dir().join(format!("hitch_flat_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut peaks = Vec::new();
    for runs in [10_000u64, 1_000_000, 1_000_000_000, 1_000_000_000_000] {
        let file = dir.join(format!("big{runs}.toml"));
        std::fs::write(
            &file,
            format!("name = \"big\"\nscenario = \"hover\"\nruns = {runs}\nseed = 3\nmetrics = [\"rms_pos_err_m\"]\n"),
        )
        .unwrap();
        let out = dir.join(format!("out{runs}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_hitch"))
            .args(["campaign", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let rows = out.join("runs.csv");
        let t0 = Instant::now();
        while std::fs::read_to_string(&rows).map_or(0, |s| s.lines().count()) < 3 {
            assert!(t0.elapsed().as_secs() < 60, "{runs} runs: no rows after a minute");
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_secs(1));
        assert!(child.try_wait().unwrap().is_none(), "{runs} runs: the campaign ended early");
        peaks.push((runs, status_kib(child.id(), "VmHWM:")));
        let sent = Instant::now();
        assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
        let code = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s.code();
            }
            if sent.elapsed() > Duration::from_secs(10) {
                child.kill().unwrap();
                panic!("{runs} runs: still running 10 s after SIGINT");
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let took = sent.elapsed();
        assert_eq!(code, Some(130), "{runs} runs");
        assert!(took < Duration::from_secs(1), "{runs} runs: {took:?} from SIGINT to exit");
        let meta = std::fs::read_to_string(out.join("campaign.json")).unwrap();
        assert!(
            meta.contains(&format!("\"runs_total\": {runs}")) && meta.contains("\"complete\": false"),
            "{meta}"
        );
        let flown = std::fs::read_to_string(&rows).unwrap().lines().count() as u64 - 1;
        assert!(meta.contains(&format!("\"runs_finished\": {flown}")), "{flown} rows: {meta}");
        let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
        assert!(summary.contains(&format!("**missing {} runs**", runs - flown)), "{summary}");
    }
    eprintln!("peak resident memory by run count (KiB): {peaks:?}");
    let base = peaks[0].1;
    for &(runs, kib) in &peaks {
        assert!(
            kib <= base + 8 * 1024,
            "peak resident memory {kib} KiB at {runs} runs, {base} KiB at 10^4: {peaks:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
