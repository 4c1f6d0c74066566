//! Progress of a batch on stderr: a bar on a terminal, a line per case otherwise.

use crate::batch::{Case, CaseResult, meets};
use std::io::IsTerminal;

/// Progress of a batch on stderr.
pub(super) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    done: std::sync::atomic::AtomicUsize,
    bad: std::sync::atomic::AtomicUsize,
    total: usize,
}

impl Progress {
    pub(super) fn new(total: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} cases, eta {eta}  {msg}",
            ) {
                b.set_style(style.progress_chars("=> "));
            }
            b
        });
        Progress {
            bar,
            done: 0.into(),
            bad: 0.into(),
            total,
        }
    }

    pub(super) fn done(&self, c: &Case, r: &CaseResult) {
        use std::sync::atomic::Ordering::Relaxed;
        let n = self.done.fetch_add(1, Relaxed) + 1;
        let ok = meets(&c.expected, r);
        let line = format!(
            "[{n:>w$}/{}] {:<12} {} [{}] ({:.3} s){}",
            self.total,
            r.outcome.to_string(),
            c.task,
            c.id,
            r.wall_time_s,
            if ok { "" } else { "  NOT AS EXPECTED" },
            w = self.total.to_string().len()
        );
        match &self.bar {
            Some(b) => {
                if !ok {
                    let bad = self.bad.fetch_add(1, Relaxed) + 1;
                    b.println(line);
                    b.set_message(format!("{bad} not as expected"));
                }
                b.inc(1);
            }
            None => eprintln!("{line}"),
        }
    }

    pub(super) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
