//! Per-arm work spread over threads with results in arm order, so that the outcome is the same
//! for every thread count. Owns only the split, not the work.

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
}
