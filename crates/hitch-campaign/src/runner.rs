//! The parallel runner: independent jobs on a rayon pool, results handed over in index order.
//!
//! Workers take the next job from a shared counter, so jobs start in index order and finish
//! nearly in it; the calling thread receives the results and passes them to the sink strictly
//! in order, holding back the few that finish early. The sink therefore sees the same sequence
//! on one thread or many, and what it holds stays as small as the number of workers (not the
//! number of jobs). When the interrupt flag is set, no new job starts; the sink still gets
//! every job that finished, in order, and [`Completion::missing`] lists the others.

use crate::runs::Runs;
use std::collections::{BTreeMap, BTreeSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How a batch of jobs ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Completion {
    /// Jobs whose results reached the sink.
    pub finished: u64,
    /// Jobs that did not run, or whose run was cut short, because the batch was interrupted
    /// (or the sink failed), in index order.
    pub missing: Runs,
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

    /// Run `job` for every run in `runs` and pass each result to `sink` in the order of
    /// `runs`. A job that panics stops the batch and the panic is resumed here, after the
    /// finished results have reached the sink. A sink error stops the batch and is returned.
    pub fn run<T, E>(
        &mut self,
        runs: &Runs,
        job: impl Fn(u64) -> Outcome<T> + Sync,
        sink: impl FnMut(u64, T) -> Result<(), E>,
    ) -> Result<Completion, E>
    where
        T: Send,
    {
        self.run_grouped(runs, 1, |ix| vec![job(ix[0])], sink)
    }

    /// [`Runner::run`] with jobs that take `group` consecutive runs of `runs` at once (the
    /// last group may be shorter) and give one outcome per run, in order: runs flown side by
    /// side in vector lanes. The sink, the order, the progress (per run) and the interrupt
    /// behave as in [`Runner::run`]; a group that panics loses all its runs.
    ///
    /// Memory is flat in the number of runs: the runs are looked up one group at a time
    /// ([`Runs::get`]), and what the runner holds is the reorder buffer (a few groups per
    /// worker) and the runs it lost to an interrupt.
    pub fn run_grouped<T, E>(
        &mut self,
        runs: &Runs,
        group: usize,
        job: impl Fn(&[u64]) -> Vec<Outcome<T>> + Sync,
        mut sink: impl FnMut(u64, T) -> Result<(), E>,
    ) -> Result<Completion, E>
    where
        T: Send,
    {
        let group = group.max(1) as u64;
        let total = runs.len();
        let groups = total.div_ceil(group);
        let next = AtomicU64::new(0);
        let stop = AtomicBool::new(false);
        let start = Instant::now();
        let workers = (self.threads as u64).min(groups).max(1) as usize;
        let (tx, rx) = mpsc::channel::<(u64, std::thread::Result<Vec<Outcome<T>>>)>();
        let mut done = 0u64;
        let mut sink_error = None;
        let mut panic = None;
        // Runs passed over in order because they will never deliver (interrupted, panicked),
        // and the position up to which everything else was delivered.
        let mut lost: Vec<u64> = Vec::new();
        let mut want = 0u64;
        // Runs delivered after the in-order front stopped (finished out of order).
        let mut late: Vec<u64> = Vec::new();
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
                        let span: Vec<u64> = runs.slice(k * group..(k + 1) * group).iter().collect();
                        let r = catch_unwind(AssertUnwindSafe(|| job(&span)));
                        if tx.send((k, r)).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(tx);
            // The reorder buffer: results that finished before an earlier one, by position.
            let mut held: BTreeMap<u64, (u64, T)> = BTreeMap::new();
            let mut deliver = |run: u64, t: T, sink_error: &mut Option<E>, done: &mut u64| -> bool {
                if sink_error.is_some() {
                    return false;
                }
                match sink(run, t) {
                    Ok(()) => {
                        *done += 1;
                        if let Some(p) = progress.as_mut() {
                            p(Progress { done: *done, total, elapsed: start.elapsed() });
                        }
                        true
                    }
                    Err(e) => {
                        *sink_error = Some(e);
                        stop.store(true, Ordering::Relaxed);
                        false
                    }
                }
            };
            // Positions that will never deliver (interrupted, panicked): the front skips them.
            let mut gone: BTreeSet<u64> = BTreeSet::new();
            for (g, r) in rx.iter() {
                let span = g * group..((g + 1) * group).min(total);
                match r {
                    Ok(outcomes) => {
                        let mut outcomes = outcomes.into_iter();
                        for k in span {
                            // A job that gave fewer outcomes than runs lost the rest.
                            match outcomes.next() {
                                Some(Outcome::Done(t)) => {
                                    let run = runs.get(k).expect("a position of the batch");
                                    held.insert(k, (run, t));
                                }
                                Some(Outcome::Interrupted) | None => {
                                    gone.insert(k);
                                }
                            }
                        }
                    }
                    Err(p) => {
                        gone.extend(span);
                        stop.store(true, Ordering::Relaxed);
                        panic.get_or_insert(p);
                    }
                }
                while want < total {
                    if let Some((run, t)) = held.remove(&want) {
                        if !deliver(run, t, &mut sink_error, &mut done) {
                            break;
                        }
                    } else if gone.remove(&want) {
                        lost.push(runs.get(want).expect("a position of the batch"));
                    } else {
                        break;
                    }
                    want += 1;
                }
            }
            // Interrupted or stopped: what finished out of order still goes out, in order.
            for (_, (run, t)) in std::mem::take(&mut held) {
                if deliver(run, t, &mut sink_error, &mut done) {
                    late.push(run);
                }
            }
        });
        if let Some(p) = panic {
            std::panic::resume_unwind(p);
        }
        if let Some(e) = sink_error {
            return Err(e);
        }
        // Missing: the runs passed over, then everything from the front on but the late ones.
        let missing = Runs::from_iter(lost).then(&runs.slice(want..total).without(late));
        Ok(Completion { finished: done, missing })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn squares(threads: usize) -> Vec<(u64, u64)> {
        let mut got = Vec::new();
        let idx = Runs::range(0..200);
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
        let idx = Runs::range(10..60);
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
        assert!(!got.contains(&30) && c.missing.contains(30));
        assert_eq!(got.len() as u64 + c.missing.len(), 50);
        assert_eq!(c.finished, got.len() as u64);
        let mut all: Vec<u64> = got.iter().copied().chain(c.missing.iter()).collect();
        all.sort();
        assert_eq!(all, idx.iter().collect::<Vec<_>>());
    }

    #[test]
    fn a_batch_of_a_trillion_runs_is_never_listed() {
        // 2^40 runs (the campaign's limit): the runner hands them out from one piece and an
        // interrupt after a thousand results leaves one tail and a few runs in flight missing:
        // memory in the workers, not the runs (listing them would take 8 TiB).
        let flag = Arc::new(AtomicBool::new(false));
        let total = 1u64 << 40;
        let idx = Runs::range(0..total);
        let mut got: Vec<u64> = Vec::new();
        let f2 = flag.clone();
        let c = Runner::new(2)
            .interrupt(flag.clone())
            .run(
                &idx,
                |i| if f2.load(Ordering::Relaxed) { Outcome::Interrupted } else { Outcome::Done(i) },
                |i, v| {
                    assert_eq!(i, v);
                    got.push(i);
                    if got.len() == 1000 {
                        flag.store(true, Ordering::Relaxed);
                    }
                    Ok::<(), ()>(())
                },
            )
            .unwrap();
        assert!(got.windows(2).all(|w| w[0] < w[1]) && got.len() >= 1000);
        assert_eq!(c.finished, got.len() as u64);
        assert_eq!(c.missing.len(), total - got.len() as u64);
        assert!(got.iter().all(|&i| !c.missing.contains(i)));
        assert!(c.missing.first().is_some_and(|m| m >= 1000));
        assert!(c.missing.to_string().len() < 80, "{}", c.missing);
    }

    #[test]
    fn a_sink_error_stops_the_batch() {
        let idx = Runs::range(0..100);
        let mut seen = 0;
        let e = Runner::new(2).run(&idx, Outcome::Done, |i, _| {
            seen += 1;
            if i == 5 { Err(format!("disk full at {i}")) } else { Ok(()) }
        });
        assert_eq!(e.unwrap_err(), "disk full at 5");
        assert_eq!(seen, 6);
    }
}
