//! Progress on stderr for long commands: a bar with ETA on a terminal, plain timed lines when
//! stderr is piped, nothing under `--json` or `--quiet`.
//!
//! The library reports through callbacks (`(done, total)`, from any thread); a [`Progress`]
//! turns them into output. When piped, a heartbeat thread prints one line every
//! [`LINE_INTERVAL`] (or `SDFBAKE_PROGRESS_INTERVAL` seconds), also while the library is in a
//! phase that reports nothing (building the BVH, the sign pass of a narrow band), so a long
//! piped run shows that it is alive within a few seconds. Runs shorter than the interval print
//! nothing.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Seconds between plain progress lines when stderr is not a terminal.
pub const LINE_INTERVAL: f64 = 2.0;

/// Set once from the global `--quiet` flag.
static QUIET: OnceLock<bool> = OnceLock::new();

/// Records the global `--quiet` flag (called once by `main`).
pub fn set_quiet(quiet: bool) {
    let _ = QUIET.set(quiet);
}

fn quiet() -> bool {
    QUIET.get().copied().unwrap_or(false)
}

/// The interval of plain lines: `SDFBAKE_PROGRESS_INTERVAL` (seconds, at least 0.01) if set
/// and valid, else [`LINE_INTERVAL`]. The variable exists so tests can see lines from short
/// runs.
fn line_interval() -> Duration {
    let s = std::env::var("SDFBAKE_PROGRESS_INTERVAL")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(LINE_INTERVAL);
    Duration::from_secs_f64(s.max(0.01))
}

/// What the phase has done so far.
struct State {
    label: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
    phase_start: Mutex<Instant>,
    stop: AtomicBool,
    printed: AtomicBool,
}

/// `12.3 s`, `4 min 05 s`, `1 h 02 min`.
fn duration_text(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.max(0.0);
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

impl State {
    /// One plain line: `sdfbake: baking: 37% (12/32), 4.1 s, ETA 7.0 s`.
    fn line(&self, start: Instant) -> String {
        let label = self.label.lock().map(|l| l.clone()).unwrap_or_default();
        let (done, total) = (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        );
        let phase = self
            .phase_start
            .lock()
            .map(|t| t.elapsed().as_secs_f64())
            .unwrap_or(0.0);
        let elapsed = start.elapsed().as_secs_f64();
        if total == 0 {
            return format!("sdfbake: {label}: {} elapsed", duration_text(elapsed));
        }
        let frac = (done as f64 / total as f64).min(1.0);
        let eta = if done > 0 {
            format!(
                ", ETA {}",
                duration_text(phase * (total - done.min(total)) as f64 / done as f64)
            )
        } else {
            String::new()
        };
        format!(
            "sdfbake: {label}: {:.0}% ({done}/{total}), {} elapsed{eta}",
            100.0 * frac,
            duration_text(elapsed)
        )
    }
}

enum Sink {
    Off,
    Bar(indicatif::ProgressBar),
    Lines {
        state: Arc<State>,
        thread: Option<std::thread::JoinHandle<()>>,
    },
}

/// Progress of one command on stderr; see the module docs. Phases ([`Progress::phase`]) name
/// what is running; [`Progress::update`] is the library callback's target.
pub struct Progress {
    sink: Sink,
    start: Instant,
}

impl Progress {
    /// Progress for a command, shown unless `show` is false (`--json`) or `--quiet` was given.
    /// `label` names the first phase.
    pub fn new(show: bool, label: &str) -> Progress {
        let start = Instant::now();
        if !show || quiet() {
            return Progress {
                sink: Sink::Off,
                start,
            };
        }
        if std::io::stderr().is_terminal() {
            // Length 1 at position 0 until the phase reports steps: indicatif shows a length
            // of 0 as 100%.
            let bar = indicatif::ProgressBar::new(1);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{msg} [{wide_bar}] {percent}% ({elapsed}, ETA {eta})",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            bar.set_message(label.to_string());
            // Ticks keep the elapsed time moving through phases that report nothing.
            bar.enable_steady_tick(Duration::from_millis(200));
            return Progress {
                sink: Sink::Bar(bar),
                start,
            };
        }
        let state = Arc::new(State {
            label: Mutex::new(label.to_string()),
            done: AtomicU64::new(0),
            total: AtomicU64::new(0),
            phase_start: Mutex::new(start),
            stop: AtomicBool::new(false),
            printed: AtomicBool::new(false),
        });
        let s = state.clone();
        let interval = line_interval();
        let thread = std::thread::Builder::new()
            .name("progress".into())
            .spawn(move || {
                loop {
                    std::thread::park_timeout(interval);
                    if s.stop.load(Ordering::Relaxed) {
                        break;
                    }
                    eprintln!("{}", s.line(start));
                    s.printed.store(true, Ordering::Relaxed);
                }
            })
            .ok();
        Progress {
            sink: Sink::Lines { state, thread },
            start,
        }
    }

    /// Starts a new phase called `label`, with nothing done yet.
    pub fn phase(&self, label: &str) {
        match &self.sink {
            Sink::Off => {}
            Sink::Bar(b) => {
                b.set_message(label.to_string());
                b.reset();
                b.set_length(1);
                b.set_position(0);
            }
            Sink::Lines { state, .. } => {
                if let Ok(mut l) = state.label.lock() {
                    *l = label.to_string();
                }
                if let Ok(mut t) = state.phase_start.lock() {
                    *t = Instant::now();
                }
                state.done.store(0, Ordering::Relaxed);
                state.total.store(0, Ordering::Relaxed);
            }
        }
    }

    /// `done` of `total` units of the current phase are finished. Callable from any thread.
    pub fn update(&self, done: u64, total: u64) {
        match &self.sink {
            Sink::Off => {}
            Sink::Bar(b) => {
                b.set_length(total);
                b.set_position(done);
            }
            Sink::Lines { state, .. } => {
                state.total.store(total, Ordering::Relaxed);
                // Callbacks from several threads can arrive out of order: keep the largest.
                state.done.fetch_max(done, Ordering::Relaxed);
            }
        }
    }

    /// The callback form of [`Progress::update`] for the library's progress hooks.
    pub fn callback(&self) -> impl Fn(u64, u64) + Sync + '_ {
        move |d, t| self.update(d, t)
    }

    /// Ends the output: clears the bar, or, when lines were printed, prints the total time.
    pub fn finish(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        match std::mem::replace(&mut self.sink, Sink::Off) {
            Sink::Off => {}
            Sink::Bar(b) => b.finish_and_clear(),
            Sink::Lines { state, thread } => {
                state.stop.store(true, Ordering::Relaxed);
                if let Some(t) = thread {
                    t.thread().unpark();
                    let _ = t.join();
                }
                if state.printed.load(Ordering::Relaxed) {
                    eprintln!(
                        "sdfbake: done in {}",
                        duration_text(self.start.elapsed().as_secs_f64())
                    );
                }
            }
        }
    }
}

impl Drop for Progress {
    /// An error return ends the progress too (without the "done" line's claim being wrong: it
    /// only says how long the command ran).
    fn drop(&mut self) {
        self.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_naturally() {
        assert_eq!(duration_text(4.06), "4.1 s");
        assert_eq!(duration_text(125.0), "2 min 05 s");
        assert_eq!(duration_text(3720.0), "1 h 02 min");
        assert_eq!(duration_text(f64::INFINITY), "?");
    }

    #[test]
    fn a_line_has_percent_counts_and_eta() {
        let start = Instant::now() - Duration::from_secs(4);
        let s = State {
            label: Mutex::new("baking".into()),
            done: AtomicU64::new(1),
            total: AtomicU64::new(4),
            phase_start: Mutex::new(start),
            stop: AtomicBool::new(false),
            printed: AtomicBool::new(false),
        };
        let l = s.line(start);
        // A quarter done after 4 s: 12 s to go.
        assert!(
            l.starts_with("sdfbake: baking: 25% (1/4), 4.0 s elapsed, ETA 12.0 s"),
            "{l}"
        );
        s.total.store(0, Ordering::Relaxed);
        assert!(s.line(start).ends_with("4.0 s elapsed"));
    }
}
