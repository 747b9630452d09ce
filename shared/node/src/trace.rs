//! Latency trace (opt-in, `[run] trace = true`): a process stamps the messages it publishes
//! with the host's monotonic clock and writes `OUT/<name>.trace.csv` (`t_ns,mono_ns`) when it
//! ends (on drop). The IMU driver stamps a sample just before it publishes it, the strapdown a solution
//! once its subscribers were notified; matched by `t_ns`, the two give the pipeline's latency
//! from IMU sample to corrected solution. Stamps are kept in memory (no I/O on the hot path).

use std::io::Write;
use std::path::PathBuf;
use strapnav_bus::mono_ns;

pub struct Trace {
    path: PathBuf,
    stamps: Vec<(i64, i64)>,
    /// published but not yet notified
    waiting: Vec<i64>,
}

impl Trace {
    /// The trace of process `name`, when the run asks for one.
    pub fn new(spec: &crate::RunSpec, name: &str) -> Option<Self> {
        spec.timing.trace.then(|| Self {
            path: spec.out.dir.join(format!("{name}.trace.csv")),
            stamps: Vec::with_capacity(1 << 16),
            waiting: Vec::new(),
        })
    }

    /// Message `t_ns` is published now.
    pub fn stamp(&mut self, t_ns: i64) {
        self.stamps.push((t_ns, mono_ns()));
    }

    /// Message `t_ns` was sent; its subscribers are told later ([`Trace::notified`]).
    pub fn sent(&mut self, t_ns: i64) {
        self.waiting.push(t_ns);
    }

    /// The subscribers were notified of everything sent since the last call.
    pub fn notified(&mut self) {
        let now = mono_ns();
        self.stamps.extend(self.waiting.drain(..).map(|t| (t, now)));
    }

    /// Write the trace (a failure is logged: a trace never fails a run). Also on drop.
    fn write(&self) {
        let result = std::fs::File::create(&self.path).and_then(|f| {
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "t_ns,mono_ns")?;
            for (t, m) in &self.stamps {
                writeln!(w, "{t},{m}")?;
            }
            w.flush()
        });
        if let Err(e) = result {
            tracing::warn!("latency trace {}: {e}", self.path.display());
        }
    }
}

impl Drop for Trace {
    fn drop(&mut self) {
        self.write();
    }
}
