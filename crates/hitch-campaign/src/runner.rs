//! The parallel runner: independent jobs on a rayon pool, results handed over in index order.
//!
//! Workers take the next job from a shared counter, so jobs start in index order and finish
//! nearly in it; the calling thread receives the results and passes them to the sink strictly
//! in order, holding back the few that finish early. The sink therefore sees the same sequence
//! on one thread or many, and what it holds stays as small as the number of workers (not the
//! number of jobs). When the interrupt flag is set, no new job starts; the sink still gets
//! every job that finished, in order, and [`Completion::missing`] lists the others.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How a batch of jobs ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Completion {
    /// Jobs whose results reached the sink.
    pub finished: u64,
    /// Jobs that did not run, or whose run was cut short, because the batch was interrupted
    /// (or the sink failed), in index order.
    pub missing: Vec<u64>,
}

impl Completion {
    /// Every job finished.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty()
    }
}

/// Progress of a batch, reported to [`Runner::progress`] after each result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Results handed to the sink so far.
    pub done: u64,
    /// Jobs in the batch.
    pub total: u64,
    /// Wall time since the start.
    pub elapsed: Duration,
}

impl Progress {
    /// Estimated time to the end at the rate so far (`None` before the first result).
    pub fn eta(&self) -> Option<Duration> {
        (self.done > 0).then(|| self.elapsed.mul_f64((self.total - self.done) as f64 / self.done as f64))
    }
}

/// What a job gives back.
pub enum Outcome<T> {
    /// A result for the sink.
    Done(T),
    /// The job was cut short by the interrupt flag: counted as missing.
    Interrupted,
}

/// A pool of workers for independent jobs.
pub struct Runner {
    threads: usize,
    interrupt: Option<Arc<AtomicBool>>,
    progress: Option<Box<dyn FnMut(Progress)>>,
}

impl Default for Runner {
    fn default() -> Self {
        Self::new(0)
    }
}

impl Runner {
    /// A runner on `threads` workers; 0 means one per core.
    pub fn new(threads: usize) -> Self {
        let threads =
            if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
        Self { threads, interrupt: None, progress: None }
    }

    /// The number of workers.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Stop starting jobs when `flag` is set (Ctrl-C). Jobs should watch it too and return
    /// [`Outcome::Interrupted`] when cut short.
    pub fn interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// The interrupt flag, if one was set.
    pub fn interrupt_flag(&self) -> Option<Arc<AtomicBool>> {
        self.interrupt.clone()
    }

    /// Report progress after each result (on the calling thread).
    pub fn progress(mut self, f: impl FnMut(Progress) + 'static) -> Self {
        self.progress = Some(Box::new(f));
        self
    }

    /// Run `job` for every index in `indices` and pass each result to `sink` in the order of
    /// `indices`. A job that panics stops the batch and the panic is resumed here, after the
    /// finished results have reached the sink. A sink error stops the batch and is returned.
    pub fn run<T, E>(
        &mut self,
        indices: &[u64],
        job: impl Fn(u64) -> Outcome<T> + Sync,
        sink: impl FnMut(u64, T) -> Result<(), E>,
    ) -> Result<Completion, E>
    where
        T: Send,
    {
        self.run_grouped(indices, 1, |ix| vec![job(ix[0])], sink)
    }

    /// [`Runner::run`] with jobs that take `group` consecutive indices of `indices` at once (the
    /// last group may be shorter) and give one outcome per index, in order: runs flown side by
    /// side in vector lanes. The sink, the order, the progress (per index) and the interrupt
    /// behave as in [`Runner::run`]; a group that panics loses all its indices.
    pub fn run_grouped<T, E>(
        &mut self,
        indices: &[u64],
        group: usize,
        job: impl Fn(&[u64]) -> Vec<Outcome<T>> + Sync,
        mut sink: impl FnMut(u64, T) -> Result<(), E>,
    ) -> Result<Completion, E>
    where
        T: Send,
    {
        let group = group.max(1);
        let total = indices.len();
        let groups = total.div_ceil(group);
        let next = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let start = Instant::now();
        let workers = self.threads.min(groups).max(1);
        let (tx, rx) = mpsc::channel::<(usize, std::thread::Result<Vec<Outcome<T>>>)>();
        let mut finished = vec![false; total];
        let mut done = 0u64;
        let mut sink_error = None;
        let mut panic = None;
        // Like `std::thread::spawn`, this panics only when the OS cannot start a thread.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .build()
            .expect("the operating system could not start the campaign's worker threads");
        let progress = &mut self.progress;
        let interrupt = &self.interrupt;
        pool.in_place_scope(|s| {
            for _ in 0..workers {
                let tx = tx.clone();
                let (next, stop, job) = (&next, &stop, &job);
                let interrupt = interrupt.clone();
                s.spawn(move |_| {
                    loop {
                        if stop.load(Ordering::Relaxed)
                            || interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
                        {
                            break;
                        }
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        if k >= groups {
                            break;
                        }
                        let span = &indices[k * group..((k + 1) * group).min(total)];
                        let r = catch_unwind(AssertUnwindSafe(|| job(span)));
                        if tx.send((k, r)).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(tx);
            // The reorder buffer: results that finished before an earlier one.
            let mut held: BTreeMap<usize, T> = BTreeMap::new();
            let mut want = 0usize;
            let mut deliver = |k: usize, t: T, sink_error: &mut Option<E>, done: &mut u64| {
                if sink_error.is_some() {
                    return;
                }
                match sink(indices[k], t) {
                    Ok(()) => {
                        finished[k] = true;
                        *done += 1;
                        if let Some(p) = progress.as_mut() {
                            p(Progress { done: *done, total: total as u64, elapsed: start.elapsed() });
                        }
                    }
                    Err(e) => {
                        *sink_error = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                }
            };
            // Jobs that will never deliver (interrupted, panicked): the buffer skips them.
            let mut gone = vec![false; total];
            for (g, r) in rx.iter() {
                let span = g * group..((g + 1) * group).min(total);
                match r {
                    Ok(outcomes) => {
                        let mut outcomes = outcomes.into_iter();
                        for k in span {
                            // A job that gave fewer outcomes than indices lost the rest.
                            match outcomes.next() {
                                Some(Outcome::Done(t)) => {
                                    held.insert(k, t);
                                }
                                Some(Outcome::Interrupted) | None => gone[k] = true,
                            }
                        }
                    }
                    Err(p) => {
                        span.for_each(|k| gone[k] = true);
                        stop.store(true, Ordering::Relaxed);
                        panic.get_or_insert(p);
                    }
                }
                while want < total {
                    if let Some(t) = held.remove(&want) {
                        deliver(want, t, &mut sink_error, &mut done);
                    } else if !gone[want] {
                        break;
                    }
                    want += 1;
                }
            }
            // Interrupted or stopped: what finished out of order still goes out, in order.
            for (k, t) in std::mem::take(&mut held) {
                deliver(k, t, &mut sink_error, &mut done);
            }
        });
        if let Some(p) = panic {
            std::panic::resume_unwind(p);
        }
        if let Some(e) = sink_error {
            return Err(e);
        }
        let missing = indices.iter().zip(&finished).filter(|(_, f)| !**f).map(|(i, _)| *i).collect();
        Ok(Completion { finished: done, missing })
    }
}

/// `3, 5-9, 12` for a sorted list of indices (for messages).
pub fn ranges(indices: &[u64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        out.push(if j == i { indices[i].to_string() } else { format!("{}-{}", indices[i], indices[j]) });
        i = j + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn squares(threads: usize) -> Vec<(u64, u64)> {
        let mut got = Vec::new();
        let idx: Vec<u64> = (0..200).collect();
        let c = Runner::new(threads)
            .run(
                &idx,
                |i| {
                    // Uneven job lengths, so jobs finish out of order on many threads.
                    let mut x = i;
                    for _ in 0..((i * 7919) % 5000) {
                        x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                    }
                    std::hint::black_box(x);
                    Outcome::Done(i * i)
                },
                |i, v| {
                    got.push((i, v));
                    Ok::<(), ()>(())
                },
            )
            .unwrap();
        assert!(c.is_complete());
        assert_eq!(c.finished, 200);
        got
    }

    #[test]
    fn results_arrive_in_order_on_any_number_of_threads() {
        let one = squares(1);
        assert_eq!(one, (0..200).map(|i| (i, i * i)).collect::<Vec<_>>());
        assert_eq!(squares(2), one);
        assert_eq!(squares(4), one);
    }

    #[test]
    fn an_interrupt_keeps_finished_results_and_lists_the_rest() {
        let flag = Arc::new(AtomicBool::new(false));
        let f2 = flag.clone();
        let idx: Vec<u64> = (10..60).collect();
        let mut got = Vec::new();
        let c = Runner::new(2)
            .interrupt(flag.clone())
            .run(
                &idx,
                move |i| {
                    if i == 30 {
                        f2.store(true, Ordering::Relaxed);
                        return Outcome::Interrupted;
                    }
                    Outcome::Done(i)
                },
                |i, v| {
                    assert_eq!(i, v);
                    got.push(i);
                    Ok::<(), ()>(())
                },
            )
            .unwrap();
        // Sorted, no duplicates, and finished + missing is the whole batch.
        assert!(got.windows(2).all(|w| w[0] < w[1]));
        assert!(!got.contains(&30) && c.missing.contains(&30));
        assert_eq!(got.len() as u64 + c.missing.len() as u64, 50);
        assert_eq!(c.finished, got.len() as u64);
        let mut all: Vec<u64> = got.iter().chain(&c.missing).copied().collect();
        all.sort();
        assert_eq!(all, idx);
    }

    #[test]
    fn a_sink_error_stops_the_batch() {
        let idx: Vec<u64> = (0..100).collect();
        let mut seen = 0;
        let e = Runner::new(2).run(&idx, Outcome::Done, |i, _| {
            seen += 1;
            if i == 5 { Err(format!("disk full at {i}")) } else { Ok(()) }
        });
        assert_eq!(e.unwrap_err(), "disk full at 5");
        assert_eq!(seen, 6);
    }

    #[test]
    fn ranges_are_compact() {
        assert_eq!(ranges(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
        assert_eq!(ranges(&[]), "");
    }
}
