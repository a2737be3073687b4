//! `morphgen bench --quick`: the report is written and internally consistent. Times are
//! not asserted (the machines are shared); the checks are on what the bench computes
//! besides time: phase shares that add up, the FE strip against the material point, the
//! allocation count of assembly, throughput rows for each thread count.

use std::process::Command;

#[test]
fn bench_quick_writes_a_consistent_report() {
    let dir = std::env::temp_dir().join(format!("morphgen-bench-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let out = Command::new(env!("CARGO_BIN_EXE_morphgen"))
        .args(["bench", "--quick", "--repeats", "1", "--threads", "2", "--scene", "photo_point", "--scene"])
        .arg("lce_crosslink_beam")
        .arg("--configs")
        .arg(&configs)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.join("bench.md").is_file());
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    let samples = r["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 4, "two scenes × draft, standard");
    for s in samples {
        assert_eq!(s["status"], "ok", "{s}");
        let wall = s["wall_s"].as_f64().unwrap();
        let split: f64 = s["split_s"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
        assert!((split - wall).abs() <= 1e-6 + 1e-3 * wall, "phases {split} against wall {wall}");
    }
    let beam = samples.iter().find(|s| s["scene"] == "lce_crosslink_beam").unwrap();
    let fact = beam["split_s"][2].as_f64().unwrap();
    assert!(fact > 0.0, "the beam factorizes: {beam}");
    let kin = samples.iter().find(|s| s["scene"] == "photo_point").unwrap()["split_s"][6].as_f64().unwrap();
    assert!(kin > 0.0, "photo_point spends its time in kinetics");
    let threads: Vec<u64> =
        r["throughput"].as_array().unwrap().iter().map(|t| t["threads"].as_u64().unwrap()).collect();
    assert_eq!(threads, [1, 2]);
    let cmp = r["comparisons"].as_array().unwrap();
    let assembly = cmp.iter().find(|c| c["what"].as_str().unwrap().starts_with("tangent assembly")).unwrap();
    assert!(assembly["note"].as_str().unwrap().starts_with("0.0 heap allocations"), "{assembly}");
    // The FE strip and the material point reach the same stretch (printed to 10 digits).
    let strip = cmp.iter().find(|c| c["what"].as_str().unwrap().starts_with("lce_strip")).unwrap();
    let note = strip["note"].as_str().unwrap();
    let nums: Vec<&str> = note.split(|c: char| !(c.is_ascii_digit() || c == '.')).filter(|s| s.len() > 5).collect();
    assert_eq!(nums.len(), 2, "{note}");
    assert_eq!(nums[0], nums[1], "{note}");
    assert!(r["scaling"].as_array().unwrap().len() == 2 && r["scaling_exponent"].as_f64().unwrap().is_finite());
    let _ = std::fs::remove_dir_all(&dir);
}
