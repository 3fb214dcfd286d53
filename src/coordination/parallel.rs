//! Per-arm (or per-item) work spread over threads with results in item order, so that the
//! outcome is the same for every thread count. Owns only the split, not the work.

/// `work(i, &mut items[i])` for every item, on at most `threads` scoped threads (contiguous
/// runs of items per thread); the results in item order. One thread (or one item) runs inline.
pub(super) fn map_mut<T, R, F>(items: &mut [T], threads: usize, work: F) -> Vec<R>
where
    T: Send,
    R: Send,
    F: Fn(usize, &mut T) -> R + Sync,
{
    let threads = threads.clamp(1, items.len().max(1));
    if threads == 1 {
        return items
            .iter_mut()
            .enumerate()
            .map(|(i, item)| work(i, item))
            .collect();
    }
    let per = items.len().div_ceil(threads);
    let work = &work;
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks_mut(per)
            .enumerate()
            .map(|(c, chunk)| {
                scope.spawn(move || {
                    chunk
                        .iter_mut()
                        .enumerate()
                        .map(|(k, item)| work(c * per + k, item))
                        .collect::<Vec<R>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(results) => results,
                // A panic in `work` is a bug; carry it to the caller as if run inline.
                Err(payload) => std::panic::resume_unwind(payload),
            })
            .collect()
    })
}

/// `work(i, &mut scratch)` for every `i` in `0..n` on at most `threads` scoped threads, each
/// with its own `scratch()`; the results in index order. Indices are claimed one at a time, so
/// uneven items (conflict regions of very different sizes) still spread over the threads. One
/// thread (or one item) runs inline.
pub(super) fn map_indices<S, R, M, F>(n: usize, threads: usize, scratch: M, work: F) -> Vec<R>
where
    R: Send,
    M: Fn() -> S + Sync,
    F: Fn(usize, &mut S) -> R + Sync,
{
    let threads = threads.clamp(1, n.max(1));
    if threads == 1 {
        let mut s = scratch();
        return (0..n).map(|i| work(i, &mut s)).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (next, scratch, work) = (&next, &scratch, &work);
    let mut slots: Vec<Option<R>> = std::iter::repeat_with(|| None).take(n).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(move || {
                    let mut s = scratch();
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if i >= n {
                            break done;
                        }
                        done.push((i, work(i, &mut s)));
                    }
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(done) => {
                    for (i, r) in done {
                        slots[i] = Some(r);
                    }
                }
                // A panic in `work` is a bug; carry it to the caller as if run inline.
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
    });
    // Every index below `n` was claimed by exactly one thread, and every thread was joined.
    slots.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every item is visited once with its own index and the results come back in item order,
    /// for more, as many and fewer threads than items.
    #[test]
    fn results_are_in_item_order_for_every_thread_count() {
        for threads in [0, 1, 2, 3, 7, 64] {
            let mut items: Vec<u64> = (0..10).map(|i| i * 10).collect();
            let out = map_mut(&mut items, threads, |i, x| {
                *x += 1;
                (i, *x)
            });
            let want: Vec<(usize, u64)> = (0..10).map(|i| (i, i as u64 * 10 + 1)).collect();
            assert_eq!(out, want, "threads {threads}");
            assert_eq!(items, (0..10).map(|i| i * 10 + 1).collect::<Vec<u64>>());
        }
        let mut none: Vec<u8> = Vec::new();
        assert!(map_mut(&mut none, 4, |_, _| 0).is_empty());
    }

    /// Dynamic claiming: every index once, each with a scratch of its own thread, the results in
    /// index order, for more, as many and fewer threads than items (and none).
    #[test]
    fn indices_come_back_in_order_for_every_thread_count() {
        for threads in [0, 1, 2, 3, 7, 64] {
            let out = map_indices(
                10,
                threads,
                || 0usize,
                |i, calls| {
                    *calls += 1;
                    (i, i * i, *calls >= 1)
                },
            );
            let want: Vec<(usize, usize, bool)> = (0..10).map(|i| (i, i * i, true)).collect();
            assert_eq!(out, want, "threads {threads}");
        }
        assert!(map_indices(0, 4, || (), |i, _| i).is_empty());
    }
}
