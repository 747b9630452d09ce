//! The integration tests' harness: build the real binaries once, start `strapnav run` (or any
//! strapnav command) from the repository root, each run in its own iceoryx2 prefix and output
//! folder, and check that a run left nothing behind: no process of it, no shared memory, no
//! iceoryx2 root folder. A run still going when its test fails is stopped (SIGTERM to the
//! launcher, which stops its processes) and its files removed, so one failure does not leak
//! into the next test.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::OnceLock;

/// The repository root (the launcher's working directory: profiles name paths from it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

/// Where this test binary's profile puts executables (`target/debug` or `target/release`).
fn profile_dir() -> PathBuf {
    // target/<dir>/deps/<test binary>
    let exe = std::env::current_exe().unwrap_or_default();
    exe.parent().and_then(Path::parent).map(Path::to_path_buf).unwrap_or_default()
}

/// Build every binary and the outside-consumer example once, in this test binary's profile
/// (the same artifacts `cargo test` uses, so nothing is built twice), and return their folder.
pub fn bins() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = profile_dir();
        let profile = if dir.file_name().is_some_and(|n| n == "release") { "release" } else { "test" };
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        // one invocation: the example built apart would resolve other features and rebuild
        // half the dependency tree
        let args = ["build", "--workspace", "--bins", "--example", "nav_listener", "--profile", profile];
        let status = Command::new(&cargo).args(args).current_dir(root()).status().expect("cargo runs"); // ok: a test environment without cargo cannot test anything
        assert!(status.success(), "cargo {} failed", args.join(" "));
        dir
    })
}

/// The `strapnav` executable.
pub fn strapnav() -> PathBuf {
    bins().join("strapnav")
}

/// The outside consumer (`shared/msgs/examples/nav_listener.rs`).
pub fn nav_listener() -> PathBuf {
    bins().join("examples").join("nav_listener")
}

/// Where the tests' output folders go, one per tag and test process (`TAG-PID`).
fn tests_root() -> PathBuf {
    std::env::temp_dir().join("strapnav-tests")
}

/// Set to keep a test process's output folders for inspection (a failure names its folder).
pub const KEEP_OUTPUT_ENV: &str = "STRAPNAV_KEEP_TEST_OUTPUT";

/// The folders this process made: removed when it exits (every test has stopped its runs by
/// then), unless [`KEEP_OUTPUT_ENV`] is set.
extern "C" fn remove_own_output() {
    if std::env::var_os(KEEP_OUTPUT_ENV).is_some() {
        return;
    }
    let suffix = format!("-{}", std::process::id());
    for e in std::fs::read_dir(tests_root()).into_iter().flatten().flatten() {
        if e.file_name().to_string_lossy().ends_with(&suffix) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Once per test process: remove what test processes no longer alive left (one killed, or
/// run with [`KEEP_OUTPUT_ENV`]), and remove our own folders when we exit.
fn clean_up_output_once() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for e in std::fs::read_dir(tests_root()).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let pid = name.rsplit('-').next().and_then(|p| p.parse::<u32>().ok());
            // kill(2) with signal 0 asks only whether the process exists (EPERM: it does)
            let alive = pid.and_then(|p| i32::try_from(p).ok()).is_some_and(|p| {
                // SAFETY: signal 0 sends nothing
                let exists = unsafe { libc::kill(p, 0) } == 0;
                exists || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
            });
            if pid.is_some() && !alive && std::env::var_os(KEEP_OUTPUT_ENV).is_none() {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
        // SAFETY: atexit(3) registers a function without arguments that only removes files
        unsafe {
            libc::atexit(remove_own_output);
        }
    });
}

/// A fresh output folder for `tag` (removed first; removed again when the test process exits,
/// see [`KEEP_OUTPUT_ENV`]).
pub fn out_dir(tag: &str) -> PathBuf {
    clean_up_output_once();
    let d = tests_root().join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temporary folder"); // ok: test set-up
    d
}

/// An iceoryx2 prefix no other test or run uses.
pub fn prefix(tag: &str) -> String {
    format!("snt_{tag}_{}_", std::process::id())
}

/// What a finished command printed.
#[derive(Debug)]
pub struct Finished {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
}

/// Run a strapnav command to its end (from the repository root).
pub fn strapnav_cmd(args: &[&str]) -> Finished {
    let o = Command::new(strapnav()).args(args).current_dir(root()).output().expect("strapnav starts"); // ok: test
    Finished {
        status: o.status,
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// The longest a test's run may take (the paper's 900 s in `--fast` takes a few minutes of a
/// loaded machine's debug build).
pub const RUN_LIMIT: std::time::Duration = std::time::Duration::from_secs(480);

/// A `strapnav run` in its own prefix and output folder.
pub struct Run {
    pub out: PathBuf,
    pub prefix: String,
    child: Option<Child>,
}

impl Run {
    /// Start `strapnav run PROFILE --out OUT --set run.prefix=P` plus `args`.
    pub fn start(tag: &str, profile: &str, args: &[&str]) -> Self {
        Self::start_in(&out_dir(tag), &prefix(tag), profile, args, None)
    }

    /// [`start`](Self::start) with a given output folder and prefix, and optionally the
    /// launcher's umask.
    pub fn start_in(out: &Path, prefix: &str, profile: &str, args: &[&str], umask: Option<u32>) -> Self {
        Self::start_with(out, prefix, profile, args, |cmd| {
            use std::os::unix::process::CommandExt;
            if let Some(mask) = umask {
                // SAFETY: umask(2) between fork and exec only swaps the child's file-mode mask
                unsafe {
                    cmd.pre_exec(move || {
                        libc::umask(mask as libc::mode_t);
                        Ok(())
                    });
                }
            }
        })
    }

    /// [`start_in`](Self::start_in) with the launcher's command adjusted by `configure`
    /// (environment, umask, …) before it starts.
    pub fn start_with(
        out: &Path,
        prefix: &str,
        profile: &str,
        args: &[&str],
        configure: impl FnOnce(&mut Command),
    ) -> Self {
        let mut cmd = Command::new(strapnav());
        cmd.arg("run")
            .arg(profile)
            .arg("--out")
            .arg(out)
            .arg("--set")
            .arg(format!("run.prefix={prefix}"))
            .args(args)
            .current_dir(root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        configure(&mut cmd);
        let child = cmd.spawn().expect("strapnav run starts"); // ok: test
        Self { out: out.to_path_buf(), prefix: prefix.to_string(), child: Some(child) }
    }

    /// The launcher's pid.
    pub fn pid(&self) -> Option<i32> {
        self.child.as_ref().and_then(|c| i32::try_from(c.id()).ok())
    }

    /// Send `signal` to the launcher (as a terminal's Ctrl-C or a service manager would).
    pub fn signal(&self, signal: i32) {
        if let Some(pid) = self.child.as_ref().and_then(|c| i32::try_from(c.id()).ok()) {
            // SAFETY: kill(2) with a valid signal on the launcher this test started
            unsafe {
                libc::kill(pid, signal);
            }
        }
    }

    /// Wait for the launcher to exit.
    pub fn wait(mut self) -> Finished {
        let child = self.child.take().expect("running"); // ok: a Run is waited for once
        // a run that hangs fails its test instead of the whole suite: past the limit the
        // launcher is told to stop (SIGTERM: it stops its processes and removes the run's files)
        let pid = child.id() as i32;
        let (done, finished) = std::sync::mpsc::channel::<()>();
        let watchdog = std::thread::spawn(move || {
            let hung = finished.recv_timeout(RUN_LIMIT).is_err();
            if hung {
                // SAFETY: kill(2) with a valid signal on the launcher this test started
                unsafe {
                    libc::kill(pid, libc::SIGTERM);
                }
            }
            hung
        });
        let o = child.wait_with_output().expect("strapnav run is reaped"); // ok: test
        let _ = done.send(());
        let hung = watchdog.join().unwrap_or(false);
        let f = Finished {
            status: o.status,
            stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        };
        assert!(!hung, "the run in {} did not end within {RUN_LIMIT:?}; it printed:\n{}", self.out.display(), f.stderr);
        f
    }

    /// Start it and wait.
    pub fn complete(tag: &str, profile: &str, args: &[&str]) -> (PathBuf, String, Finished) {
        let run = Self::start(tag, profile, args);
        let (out, prefix) = (run.out.clone(), run.prefix.clone());
        let done = run.wait();
        (out, prefix, done)
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let Some(mut child) = self.child.take() else { return };
        if let Ok(pid) = i32::try_from(child.id()) {
            // SAFETY: kill(2) on our own child's pid with a valid signal number
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        let _ = child.wait();
        for pid in processes_of(&self.out) {
            // SAFETY: as above; a process of this run that outlived its launcher
            unsafe {
                libc::kill(pid, libc::SIGKILL);
            }
        }
        for f in shm_files(&self.prefix) {
            let _ = std::fs::remove_file(f);
        }
        let _ = std::fs::remove_file(prefix_lock(&self.prefix));
        let _ = std::fs::remove_dir_all(std::env::temp_dir().join("strapnav").join(&self.prefix));
    }
}

/// Processes whose command line names the run's files (the launcher gives each `--run
/// OUT/run.toml`), found in /proc.
pub fn processes_of(out: &Path) -> Vec<i32> {
    let needle = out.join("run.toml").display().to_string();
    let me = std::process::id() as i32;
    let mut pids = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else { return pids };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else { continue };
        if pid == me {
            continue;
        }
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline"))
            && String::from_utf8_lossy(&cmd).contains(&needle)
        {
            pids.push(pid);
        }
    }
    pids
}

/// The pid of the run's process named `name` (the launcher gives each `--name NAME`).
pub fn process_named(out: &Path, name: &str) -> Option<i32> {
    let needle = format!("--name\0{name}\0");
    processes_of(out).into_iter().find(|pid| {
        std::fs::read(format!("/proc/{pid}/cmdline"))
            .map(|c| String::from_utf8_lossy(&c).contains(&needle))
            .unwrap_or(false)
    })
}

/// Send `signal` to a process (by pid) of a run the test started.
pub fn signal(pid: i32, signal: i32) {
    // SAFETY: kill(2) with a valid signal number has no memory effects
    unsafe {
        libc::kill(pid, signal);
    }
}

/// `/dev/shm` files of a prefix.
pub fn shm_files(prefix: &str) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                v.push(e.path());
            }
        }
    }
    v
}

/// Nothing of the run is left: no process, no shared memory, no iceoryx2 root folder.
pub fn assert_clean(out: &Path, prefix: &str) {
    let procs = processes_of(out);
    assert!(procs.is_empty(), "processes of the run still alive: {procs:?}");
    let shm = shm_files(prefix);
    assert!(shm.is_empty(), "shared memory left behind: {shm:?}");
    let root = std::env::temp_dir().join("strapnav").join(prefix);
    assert!(!root.exists(), "iceoryx2 root folder left behind: {}", root.display());
    let lock = prefix_lock(prefix);
    assert!(!lock.exists(), "the run's prefix lock left behind: {}", lock.display());
}

/// The launcher's lock of a prefix (held while the run lives).
pub fn prefix_lock(prefix: &str) -> PathBuf {
    PathBuf::from(format!("/dev/shm/.strapnav-{prefix}.lock"))
}

/// A solution file's rows.
pub fn solution(path: &Path) -> Vec<strapnav_io::SolutionRow> {
    let reader = strapnav_io::CsvReader::<strapnav_io::SolutionRow>::open(path).expect("solution.csv opens"); // ok: test
    let (rows, bad) = reader.read_all().expect("solution.csv reads"); // ok: test
    assert_eq!(bad.bad, 0, "bad rows in {}: {bad:?}", path.display());
    rows
}

/// The evaluator's report of a solution against a dataset.
pub fn evaluate(dataset: &Path, solution: &Path) -> strapnav_eval::Report {
    let input = strapnav_eval::EvalInput::load(dataset, solution).expect("evaluation input loads"); // ok: test
    strapnav_eval::evaluate(&input).expect("evaluation runs").0 // ok: test
}

/// Follow a run's solution with the outside consumer (`nav_listener`) until it has had
/// `count` solutions: the tests' way to wait until a live run is that far along. Returns the
/// event time of the last one (s; NaN if it printed none).
pub fn follow(prefix: &str, count: u64) -> f64 {
    use std::io::BufRead;
    let mut consumer = Command::new(nav_listener())
        .args(["--prefix", prefix, "--count", &count.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("the consumer starts"); // ok: test
    let mut last = String::new();
    if let Some(out) = consumer.stdout.take() {
        for line in std::io::BufReader::new(out).lines() {
            last = line.unwrap_or_default();
        }
    }
    // reaped, not left a zombie beside the run
    assert!(consumer.wait().is_ok_and(|s| s.success()), "the consumer failed");
    last.split(',').next().and_then(|t| t.parse::<f64>().ok()).unwrap_or(f64::NAN)
}
