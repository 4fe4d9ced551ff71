//! `qgail bench circuit --scaling`: thread scaling measured in one process, interleaved.
//!
//! The two vCPUs of a virtual machine do not run at a steady speed: on the development
//! machine a 1-thread rate pinned to one CPU has moved by up to 1.5× within a minute, and
//! the same configuration has given 2-thread ratios of 1.97 and 1.64 ten minutes apart. A
//! ratio of separate processes run seconds apart (what `scripts/thread-scaling.py` did
//! before it called this) measures that drift as much as the kernels. Here every round
//! times the configurations back to back for one short slice each (about 50 ms): one thread
//! pinned to each CPU, then all threads, one pinned to each CPU, in an order rotated from
//! round to round, and each round gives its own ratio, the all-thread rate over the mean of
//! that round's 1-thread rates. A drift slower than a round (about 200 ms) cancels in the
//! ratio, and the median over rounds drops the rounds in which a core was taken away for
//! part of a slice.
//!
//! A kernel that scales perfectly gives a ratio equal to the thread count, however unequal
//! the cores are. A fourth configuration in every round gives the ceiling the cores allow:
//! the 1-thread pools all at once, each running whole calls of its own, so that nothing is
//! shared but the machine (no call is split, no thread waits for another). Where the
//! cores slow down when all of them are busy (a shared power budget, a neighbour on the
//! host), this ceiling falls below the thread count too, and the all-thread rate over it
//! ("of the ceiling") is what the kernels' threading loses by itself.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// One slice's length.
pub const SLICE: Duration = Duration::from_millis(50);

/// Medians over the rounds.
#[derive(Debug)]
pub struct Scaling {
    /// The CPUs, one per thread of the all-thread configuration.
    pub cpus: Vec<usize>,
    /// Rounds measured.
    pub rounds: usize,
    /// Median 1-thread rate on each CPU (samples/s).
    pub per_cpu: Vec<f64>,
    /// Median all-thread rate (samples/s).
    pub all: f64,
    /// All-thread rate over the mean 1-thread rate of the same round: first quartile,
    /// median, third quartile over the rounds.
    pub ratio_to_mean: [f64; 3],
    /// Median over the rounds of the all-thread rate over the round's faster 1-thread rate.
    pub ratio_to_fastest: f64,
    /// Median summed rate of the 1-thread pools run at the same time (samples/s).
    pub independent: f64,
    /// Median over the rounds of that summed rate over the round's mean 1-thread rate.
    pub ceiling: f64,
    /// Median over the rounds of the all-thread rate over the round's summed rate.
    pub of_ceiling: f64,
}

/// The CPUs this process may run on (Linux), in increasing order.
#[cfg(target_os = "linux")]
fn allowed_cpus() -> anyhow::Result<Vec<usize>> {
    // SAFETY: `set` is a plain bit set that the call fills; its size is passed with it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    let rc =
        unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    anyhow::ensure!(
        rc == 0,
        "sched_getaffinity: {}",
        std::io::Error::last_os_error()
    );
    Ok((0..libc::CPU_SETSIZE as usize)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect())
}

/// Keeps the calling thread on `cpu` (Linux).
#[cfg(target_os = "linux")]
fn pin(cpu: usize) -> anyhow::Result<()> {
    // SAFETY: as in `allowed_cpus`; `cpu` is below CPU_SETSIZE because it came from there.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    unsafe { libc::CPU_SET(cpu, &mut set) };
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    anyhow::ensure!(
        rc == 0,
        "pinning a thread to CPU {cpu}: {}",
        std::io::Error::last_os_error()
    );
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn allowed_cpus() -> anyhow::Result<Vec<usize>> {
    Err(usage!(
        "--scaling pins threads to CPUs, which this build supports on Linux only"
    ))
}

#[cfg(not(target_os = "linux"))]
fn pin(_cpu: usize) -> anyhow::Result<()> {
    unreachable!("allowed_cpus fails first")
}

/// A pool with one thread on each of `cpus`.
fn pinned_pool(cpus: &[usize]) -> anyhow::Result<rayon::ThreadPool> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cpus.len())
        .build()?;
    pool.broadcast(|ctx| pin(cpus[ctx.index()]))
        .into_iter()
        .collect::<anyhow::Result<Vec<()>>>()?;
    Ok(pool)
}

/// `work` run repeatedly for one slice: samples per second.
fn slice(
    pool: &rayon::ThreadPool,
    work: &(dyn Fn() -> anyhow::Result<usize> + Sync),
) -> anyhow::Result<f64> {
    pool.install(|| {
        let (t0, mut done) = (Instant::now(), 0usize);
        while done == 0 || t0.elapsed() < SLICE {
            done += work()?;
        }
        Ok(done as f64 / t0.elapsed().as_secs_f64())
    })
}

/// The 1-thread pools for one slice at the same time, each on its own thread: summed rate.
fn together(
    pools: &[rayon::ThreadPool],
    work: &(dyn Fn() -> anyhow::Result<usize> + Sync),
) -> anyhow::Result<f64> {
    std::thread::scope(|s| {
        let runs: Vec<_> = pools.iter().map(|p| s.spawn(|| slice(p, work))).collect();
        runs.into_iter()
            .map(|h| h.join().expect("a slice does not panic"))
            .sum()
    })
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The middle value (the upper one of the two middle values of an even count).
pub(super) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    quantile(&v, 0.5)
}

/// Measures `work` (one call: the samples it processed) over `rounds` rounds with
/// `threads` threads (default: one per allowed CPU) against one thread on each of them.
pub fn measure(
    threads: Option<usize>,
    rounds: usize,
    work: &(dyn Fn() -> anyhow::Result<usize> + Sync),
) -> anyhow::Result<Scaling> {
    let allowed = allowed_cpus()?;
    let t = threads.unwrap_or(allowed.len());
    if !(2..=allowed.len()).contains(&t) {
        return Err(usage!(
            "--threads {t}: --scaling needs between 2 threads and one per CPU this process may use ({})",
            allowed.len()
        ));
    }
    let cpus = allowed[..t].to_vec();
    let mut pools = cpus
        .iter()
        .map(|&c| pinned_pool(&[c]))
        .collect::<anyhow::Result<Vec<_>>>()?;
    pools.push(pinned_pool(&cpus)?);
    for pool in &pools {
        pool.install(work)?; // warm-up: kept buffers, caches
    }
    // Configurations 0..t: one pinned thread each; t: all threads; t + 1: 0..t together.
    let n = t + 2;
    let mut rates = vec![Vec::with_capacity(rounds); n];
    let [mut to_mean, mut to_fastest, mut ceiling, mut of_ceiling] = [(); 4].map(|_| Vec::new());
    for round in 0..rounds {
        let mut r = vec![0.0; n];
        for k in 0..n {
            let i = (round + k) % n;
            r[i] = if i < n - 1 {
                slice(&pools[i], work)?
            } else {
                together(&pools[..t], work)?
            };
        }
        let single = &r[..t];
        let mean = single.iter().sum::<f64>() / t as f64;
        let fastest = single.iter().cloned().fold(0.0, f64::max);
        to_mean.push(r[t] / mean);
        to_fastest.push(r[t] / fastest);
        ceiling.push(r[t + 1] / mean);
        of_ceiling.push(r[t] / r[t + 1]);
        for (acc, v) in rates.iter_mut().zip(r) {
            acc.push(v);
        }
    }
    to_mean.sort_by(|a, b| a.total_cmp(b));
    let mut med: Vec<f64> = rates.into_iter().map(median).collect();
    let independent = med.pop().expect("the pools together");
    let all = med.pop().expect("the all-thread pool");
    Ok(Scaling {
        cpus,
        rounds,
        per_cpu: med,
        all,
        ratio_to_mean: [0.25, 0.5, 0.75].map(|q| quantile(&to_mean, q)),
        ratio_to_fastest: median(to_fastest),
        independent,
        ceiling: median(ceiling),
        of_ceiling: median(of_ceiling),
    })
}

impl Scaling {
    /// The figures as JSON fields.
    pub fn json(&self) -> Value {
        json!({
            "cpus": self.cpus, "threads": self.cpus.len(), "rounds": self.rounds,
            "slice_ms": SLICE.as_millis() as u64,
            "one_thread_samples_per_s": self.per_cpu, "all_threads_samples_per_s": self.all,
            "ratio_to_mean_core": self.ratio_to_mean[1],
            "ratio_to_mean_core_quartiles": [self.ratio_to_mean[0], self.ratio_to_mean[2]],
            "ratio_to_faster_core": self.ratio_to_fastest,
            "independent_samples_per_s": self.independent, "ceiling": self.ceiling,
            "of_ceiling": self.of_ceiling,
        })
    }

    /// The figures as text lines on stdout.
    pub fn print(&self) -> anyhow::Result<()> {
        let t = self.cpus.len();
        for (c, r) in self.cpus.iter().zip(&self.per_cpu) {
            out!("1 thread on CPU {c}:  {r:>14.0} samples/s")?;
        }
        out!("{t} threads, one per CPU: {:>10.0} samples/s", self.all)?;
        let [q1, m, q3] = self.ratio_to_mean;
        out!(
            "{t} threads / the mean 1-thread rate: {m:.2} (quartiles {q1:.2}–{q3:.2}; {t}.00 is perfect scaling)"
        )?;
        out!(
            "{t} threads / the faster 1-thread rate: {:.2}",
            self.ratio_to_fastest
        )?;
        out!(
            "{t} independent 1-thread pools at once: {:.0} samples/s, {:.2} × the mean 1-thread rate (the ceiling); {t} threads get {:.2} of it",
            self.independent, self.ceiling, self.of_ceiling
        )?;
        out!(
            "(medians over {} rounds; a round times each configuration for {} ms, in rotated order)",
            self.rounds,
            SLICE.as_millis()
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_sorted_list() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.25), 2.0);
        assert_eq!(quantile(&v, 0.75), 4.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0]), 3.0);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn rejects_one_thread_and_more_threads_than_cpus() {
        let work = || -> anyhow::Result<usize> { Ok(1) };
        let e = measure(Some(1), 1, &work).unwrap_err().to_string();
        assert!(e.contains("--threads 1"), "{e}");
        let e = measure(Some(10_000), 1, &work).unwrap_err().to_string();
        assert!(e.contains("--threads 10000"), "{e}");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn every_configuration_runs_on_its_pinned_cpus() {
        let cpus = allowed_cpus().unwrap();
        if cpus.len() < 2 {
            return; // nothing to compare on one CPU
        }
        // The work records the CPU it ran on: each pinned pool must stay on its CPU.
        let seen = std::sync::Mutex::new(std::collections::BTreeSet::new());
        let work = || -> anyhow::Result<usize> {
            let cpu = unsafe { libc::sched_getcpu() };
            seen.lock()
                .unwrap()
                .insert((rayon::current_num_threads(), cpu as usize));
            std::hint::black_box((0..10_000u64).sum::<u64>());
            Ok(1)
        };
        let s = measure(Some(2), 3, &work).unwrap();
        assert_eq!((s.rounds, s.per_cpu.len(), s.cpus.len()), (3, 2, 2));
        let seen = seen.into_inner().unwrap();
        let single: Vec<usize> = seen.iter().filter(|(t, _)| *t == 1).map(|p| p.1).collect();
        assert_eq!(
            single,
            s.cpus[..2],
            "1-thread pools on their CPUs: {seen:?}"
        );
        assert!(seen.iter().all(|(_, c)| s.cpus.contains(c)), "{seen:?}");
        for v in s.per_cpu.iter().chain([&s.all, &s.independent]) {
            assert!(v.is_finite() && *v > 0.0, "{s:?}");
        }
    }
}
