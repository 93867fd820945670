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
