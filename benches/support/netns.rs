//! What the DDS benchmarks share: they run themselves again inside a private network namespace
//! (`unshare -n`, as root), so no DDS packet leaves the machine.

/// In the namespace: returns. Outside it: runs this benchmark again inside one and exits with
/// its status. Also answers cargo bench's `--list` probe (exits at once).
pub fn run_inside_private_namespace() {
    if std::env::args().any(|a| a == "--list") {
        std::process::exit(0); // cargo bench's discovery probe
    }
    if std::env::var("PRESHAPE_BENCH_NETNS").is_ok() {
        return;
    }
    let me = std::env::current_exe().unwrap();
    let status = std::process::Command::new("unshare")
        .args([
            "-n",
            "sh",
            "-c",
            &format!(
                "ip link set lo up && ip link set lo multicast on && PRESHAPE_BENCH_NETNS=1 {}",
                me.display()
            ),
        ])
        // The DDS layer's log stays off (RUST_LOG turns it on).
        .env_remove("RUST_LOG")
        .status()
        .expect("unshare (root) runs the benchmark in a private network namespace");
    std::process::exit(status.code().unwrap_or(1));
}
