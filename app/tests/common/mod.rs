//! What the binary's tests share.

use std::path::Path;
use std::process::Command;

/// Checks `rrd` with `rerun rrd verify` where the CLI is installed (pip
/// install rerun-sdk==0.36.3); with FOLDSFORMER_REQUIRE_RERUN set (.ci/run)
/// a missing CLI fails the test instead of skipping the check.
pub fn rerun_verifies(rrd: &Path) {
    if !Command::new("rerun").arg("--version").output().is_ok_and(|o| o.status.success()) {
        assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_RERUN").is_none(),
            "FOLDSFORMER_REQUIRE_RERUN: no `rerun` on PATH"
        );
        return;
    }
    let v = Command::new("rerun").arg("rrd").arg("verify").arg(rrd).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&v.stdout), String::from_utf8_lossy(&v.stderr));
    assert!(v.status.success() && !text.contains("failed"), "rerun rrd verify {}: {text}", rrd.display());
}
