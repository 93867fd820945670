//! The Slurm recipe without a Slurm: `--shard slurm` reads the array variables (and refuses bad
//! ones by name), and `scripts/slurm/campaign.sbatch` and `merge.sbatch` — the files the
//! README points to and `scripts/slurm-try.sh` submits to a real Slurm — fly a campaign's
//! shards and merge them into the rows of the unsharded campaign when run as Slurm runs them
//! (bash, with the task's variables set).

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hitch_slurm_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small campaign: 24 runs of a 1 s hover.
const CAMPAIGN: &str = "name = \"slurm_test\"\nruns = 24\nseed = 4\nmetrics = [\"rms_pos_err_m\"]\n\
[scenario]\nname = \"hover\"\nduration = 1.0\nvehicle = { preset = \"generic_1kg\" }\n\
reference = { type = \"hover\", position = [0.0, 0.0, 1.0] }\ninitial = { position = [0.1, 0.0, 1.0] }\n\
[[perturb]]\npath = \"vehicle.mass\"\nrelative = 0.1\n";

/// Run `args` with the Slurm variables `vars` (and no others) in `dir`, `hitch` on the PATH.
fn run(dir: &Path, program: &str, args: &[&str], vars: &[(&str, &str)]) -> (i32, String) {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_hitch"));
    let path = format!("{}:{}", bin.parent().unwrap().display(), std::env::var("PATH").unwrap_or_default());
    let mut c = Command::new(program);
    c.args(args).current_dir(dir).env("PATH", path);
    for (k, _) in std::env::vars().filter(|(k, _)| k.starts_with("SLURM_")) {
        c.env_remove(k);
    }
    for (k, v) in vars {
        c.env(k, v);
    }
    let out = c.output().expect("runs");
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap_or(-1), text)
}

#[test]
fn the_array_variables_pick_the_shard_and_bad_ones_are_refused_by_name() {
    let dir = tmp("vars");
    std::fs::write(dir.join("c.toml"), CAMPAIGN).unwrap();
    let hitch = env!("CARGO_BIN_EXE_hitch");
    let task = |vars: &[(&str, &str)], shard: &str| {
        run(&dir, hitch, &["campaign", "c.toml", "--out", "out", "--shard", shard], vars)
    };
    // Task 5 of `--array=4-7` is shard 1 of 4, on SLURM_CPUS_PER_TASK threads.
    let (code, text) = task(
        &[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_CPUS_PER_TASK", "1"),
        ],
        "slurm",
    );
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("shard 1/4 on 1 threads"), "{text}");
    let meta = std::fs::read_to_string(dir.join("out/campaign-shard-1-of-4.json")).unwrap();
    assert!(meta.contains("\"threads\": 1") && meta.contains("\"runs_planned\": 6"), "{meta}");
    // Outside an array task, and with a list of tasks: refused (exit 2), naming the variable.
    let (code, text) = task(&[], "slurm");
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("SLURM_ARRAY_TASK_ID is not set"), "{text}");
    let (code, text) = task(
        &[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "9"),
        ],
        "slurm",
    );
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("does not have SLURM_ARRAY_TASK_COUNT = 3 tasks"), "{text}");
    let (code, text) = task(&[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "1")], "slurm/x");
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("expected slurm/N"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_repos_array_and_merge_scripts_give_the_unsharded_rows() {
    // What the README and scripts/slurm-try.sh use, read from the repo.
    let scripts = repo().join("scripts/slurm");
    let array = std::fs::read_to_string(scripts.join("campaign.sbatch")).unwrap();
    let merge = std::fs::read_to_string(scripts.join("merge.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-3") && array.contains("--shard \"$shard\""), "{array}");
    assert!(merge.contains("hitch campaign merge"), "{merge}");
    let try_it = std::fs::read_to_string(repo().join("scripts/slurm-try.sh")).unwrap();
    assert!(
        try_it.contains("scripts/slurm/campaign.sbatch") && try_it.contains("scripts/slurm/merge.sbatch")
    );
    let docs = std::fs::read_to_string(repo().join("docs/campaigns.md")).unwrap();
    assert!(
        docs.contains("sbatch --parsable scripts/slurm/campaign.sbatch")
            && docs.contains("scripts/slurm/merge.sbatch results")
    );

    let dir = tmp("scripts");
    std::fs::write(dir.join("c.toml"), CAMPAIGN).unwrap();
    let hitch = env!("CARGO_BIN_EXE_hitch");
    let (code, text) = run(&dir, hitch, &["campaign", "c.toml", "--out", "whole"], &[]);
    assert_eq!(code, 0, "{text}");
    // The array's four tasks as Slurm runs them: the script under bash with its variables;
    // task 2 first flown as a re-submission would be (an array of one, the size given).
    let sh = |args: &[&str], vars: &[(&str, &str)]| run(&dir, "bash", args, vars);
    let a = scripts.join("campaign.sbatch");
    let a = a.to_str().unwrap();
    for id in ["0", "1", "3"] {
        let (code, text) = sh(
            &[a, "c.toml", "sharded"],
            &[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
            ],
        );
        assert_eq!(code, 0, "task {id}: {text}");
    }
    let (code, text) = sh(
        &[a, "c.toml", "sharded", "4"],
        &[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "1"),
            ("SLURM_ARRAY_TASK_MIN", "2"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
        ],
    );
    assert_eq!(code, 0, "re-submitted task 2: {text}");
    let m = scripts.join("merge.sbatch");
    let (code, text) = sh(&[m.to_str().unwrap(), "sharded"], &[("SLURM_JOB_ID", "9")]);
    assert_eq!(code, 0, "merge: {text}");
    assert_eq!(
        std::fs::read(dir.join("sharded/runs.csv")).unwrap(),
        std::fs::read(dir.join("whole/runs.csv")).unwrap(),
        "the merged shards differ from the unsharded rows"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
