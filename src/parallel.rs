//! Data parallelism for the independent evaluations inside one analysis: the FET residual's
//! quadrature-point forces, the hub loads' azimuth samples, the Floquet stage matrices and their
//! design derivatives (evaluated while the previous batch is integrated, [`join`]).
//!
//! They run on rayon's process-wide pool (`RAYON_NUM_THREADS` threads, default one per core),
//! shared by all workers of a service. Every item is computed by the same operations whichever
//! thread computes it, and the callers sum the results in a fixed order afterwards, so results
//! do not depend on the thread count (tests/thread_count.rs). With a one-thread pool the items
//! run in the calling thread: handing them to the pool's single thread would only add the
//! hand-off (measured: +35 % on the FET residual).
//!
//! The analysis entry points (the trimmed response, the Floquet analysis, the sensitivities)
//! run their whole body on a pool thread ([`on_pool`]), so that the ≈ 30 parallel sections of
//! one trim are forked from inside the pool (work stealing) rather than each injected from an
//! outside thread that then sleeps until the pool wakes it (BENCHMARKS.md, session 9). With
//! more service workers than pool threads, at most as many analyses run at once as the pool has
//! threads, and a thread waiting inside one analysis for a stolen part may run another queued
//! analysis first (rayon's work stealing): throughput is unchanged, one analysis's latency can
//! grow. The default (one worker per core, one pool thread per core) has no such queue.

use rayon::prelude::*;

/// The number of threads the evaluations are spread over (the current rayon pool's).
pub fn threads() -> usize {
    rayon::current_num_threads().max(1)
}

/// `f()` on a thread of the pool: in place when called from one (or with a one-thread pool),
/// else on a pool thread while the caller waits (`rayon::scope`). The parallel sections inside
/// `f` then fork and join within the pool. `f` must not need the caller's thread-local context
/// (a tokio runtime handle, say): only the numerical entry points use it.
pub fn on_pool<R: Send, F: FnOnce() -> R + Send>(f: F) -> R {
    if threads() == 1 || rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

/// `[f(0), …, f(n − 1)]`, in order.
pub fn map<T: Send, F: Fn(usize) -> T + Sync + Send>(n: usize, f: F) -> Vec<T> {
    if threads() == 1 || n < 2 {
        (0..n).map(f).collect()
    } else {
        (0..n).into_par_iter().map(f).collect()
    }
}

/// `(a(), b())`, the two possibly at the same time on the pool (`rayon::join`); with a
/// one-thread pool, `a` then `b` in the calling thread.
pub fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    if threads() == 1 {
        let ra = a();
        (ra, b())
    } else {
        rayon::join(a, b)
    }
}

/// `f(state, &items[j], &mut out[j])` for every j, over contiguous chunks (four per thread, so
/// that a thread busy elsewhere, e.g. integrating the previous Floquet batch, leaves the others
/// most of the work), each chunk with its own `state` from `init` (reusable buffers).
pub fn for_each_chunk<I, O, S, Init, F>(items: &[I], out: &mut [O], init: Init, f: F)
where
    I: Sync,
    O: Send,
    Init: Fn() -> S + Sync + Send,
    F: Fn(&mut S, &I, &mut O) + Sync + Send,
{
    let threads = threads();
    if threads == 1 || items.len() < 2 {
        let mut state = init();
        for (i, o) in items.iter().zip(out.iter_mut()) {
            f(&mut state, i, o);
        }
        return;
    }
    let chunk = items.len().div_ceil(4 * threads);
    out.par_chunks_mut(chunk)
        .zip(items.par_chunks(chunk))
        .for_each(|(outs, items)| {
            let mut state = init();
            for (i, o) in items.iter().zip(outs.iter_mut()) {
                f(&mut state, i, o);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With more than one pool thread the body runs on one of them, and a nested call stays on
    /// that same thread (no second hand-off); with one thread it runs in the caller.
    #[test]
    fn on_pool_runs_on_a_pool_thread_once() {
        let (outer, inner) = on_pool(|| {
            (
                rayon::current_thread_index(),
                on_pool(rayon::current_thread_index),
            )
        });
        if threads() > 1 {
            assert!(outer.is_some());
        } else {
            assert_eq!(outer, None);
        }
        assert_eq!(outer, inner);
    }

    /// A panic inside the body reaches the caller (the service's `catch_unwind` sees it).
    #[test]
    fn on_pool_propagates_a_panic() {
        let caught = std::panic::catch_unwind(|| on_pool(|| panic!("inside the pool")));
        assert!(caught.is_err());
    }
}
