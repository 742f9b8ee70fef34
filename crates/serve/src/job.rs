//! The design run started from the page: one at a time, on its own thread,
//! its progress lines kept so that every page watching it (and one that
//! connects late) sees all of them, then its end.

use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum End {
    /// The design finished; the page's workbench holds its result.
    Done,
    /// The design failed, with the reason.
    Failed(String),
}

#[derive(Debug, Default)]
struct Run {
    /// Which run (1, 2, …; 0: none yet).
    number: u64,
    lines: Vec<String>,
    running: bool,
    end: Option<End>,
    /// The server is stopping: watchers end at once.
    stopping: bool,
}

/// The progress of the latest design run.
#[derive(Debug, Default)]
pub struct Progress {
    run: Mutex<Run>,
    changed: Condvar,
}

/// What a watcher has not seen yet of run `number`.
#[derive(Debug, Clone, PartialEq)]
pub struct Update {
    /// The run.
    pub number: u64,
    /// Lines after the ones already seen.
    pub lines: Vec<String>,
    /// The end, once the run is over.
    pub end: Option<End>,
    /// The server is stopping.
    pub stopping: bool,
}

impl Progress {
    /// Begin a new run; Err when one is still running.
    pub fn begin(&self) -> Result<u64, String> {
        let mut r = self.run.lock().unwrap_or_else(|p| p.into_inner());
        if r.running {
            return Err("a design is already running".into());
        }
        *r = Run { number: r.number + 1, lines: Vec::new(), running: true, end: None, stopping: r.stopping };
        self.changed.notify_all();
        Ok(r.number)
    }

    /// A progress line of the current run.
    pub fn line(&self, text: &str) {
        let mut r = self.run.lock().unwrap_or_else(|p| p.into_inner());
        r.lines.push(text.to_string());
        self.changed.notify_all();
    }

    /// End the current run.
    pub fn finish(&self, end: End) {
        let mut r = self.run.lock().unwrap_or_else(|p| p.into_inner());
        r.running = false;
        r.end = Some(end);
        self.changed.notify_all();
    }

    /// The server stops: every watcher's wait ends now ([`Update::stopping`]).
    pub fn stop(&self) {
        self.run.lock().unwrap_or_else(|p| p.into_inner()).stopping = true;
        self.changed.notify_all();
    }

    /// Whether a run is going on.
    pub fn running(&self) -> bool {
        self.run.lock().unwrap_or_else(|p| p.into_inner()).running
    }

    /// The lines of the latest run after the first `seen`, and its end;
    /// waits up to `timeout` while there is nothing new and it still runs.
    pub fn after(&self, seen: usize, timeout: Duration) -> Update {
        let r = self.run.lock().unwrap_or_else(|p| p.into_inner());
        let (r, _) = self
            .changed
            .wait_timeout_while(r, timeout, |r| r.running && !r.stopping && r.lines.len() <= seen)
            .unwrap_or_else(|p| p.into_inner());
        Update {
            number: r.number,
            lines: r.lines.get(seen..).map(<[String]>::to_vec).unwrap_or_default(),
            end: if r.running { None } else { r.end.clone() },
            stopping: r.stopping,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn a_late_watcher_sees_every_line_and_the_end_and_a_second_run_waits_for_the_first() {
        let p = Arc::new(Progress::default());
        assert_eq!(p.begin(), Ok(1));
        assert!(p.begin().is_err());
        p.line("global search");
        let q = p.clone();
        let t = std::thread::spawn(move || {
            q.line("local search");
            q.finish(End::Done);
        });
        t.join().unwrap();
        let u = p.after(0, Duration::from_millis(10));
        assert_eq!(u.lines, ["global search", "local search"]);
        assert_eq!(u.end, Some(End::Done));
        assert_eq!(p.after(2, Duration::from_millis(10)).lines, Vec::<String>::new());
        assert_eq!(p.begin(), Ok(2));
        assert_eq!(
            p.after(0, Duration::from_millis(10)),
            Update { number: 2, lines: vec![], end: None, stopping: false }
        );
    }

    #[test]
    fn stopping_ends_a_watchers_wait_at_once() {
        let p = Arc::new(Progress::default());
        p.begin().unwrap();
        let q = p.clone();
        let t = std::thread::spawn(move || q.after(0, Duration::from_secs(60)));
        std::thread::sleep(Duration::from_millis(50));
        let start = std::time::Instant::now();
        p.stop();
        let u = t.join().unwrap();
        assert!(u.stopping && u.end.is_none());
        assert!(start.elapsed() < Duration::from_secs(5));
    }
}
