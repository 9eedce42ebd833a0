//! The calibration's work spread over the machine's cores with the standard library's
//! scoped threads (the core takes no thread pool crate): each item's answer computed by
//! one thread alone and the answers returned in the items' order, so no result depends
//! on how many threads ran or how they were scheduled.

/// `f` of every item, in order, on up to the available cores; one thread for few items.
pub(super) fn par_map<T: Sync, R: Send>(
    items: &[T],
    f: &(dyn Fn(usize, &T) -> R + Sync),
) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.min(items.len());
    if threads <= 1 {
        return items.iter().enumerate().map(|(i, t)| f(i, t)).collect();
    }
    // Each thread takes the next item from a shared counter (paths differ tenfold in
    // their work), and the answers are put back in the items' order.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(t) = items.get(i) else { break };
                        out.push((i, f(i, t)));
                    }
                    out
                })
            })
            .collect();
        // A worker that panicked re-raises here, as the sequential loop would have.
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    done.sort_unstable_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn keeps_the_order() {
        let v: Vec<usize> = (0..1000).collect();
        let out = super::par_map(&v, &|i, x| i * 1000 + x);
        assert!(out.iter().enumerate().all(|(i, y)| *y == i * 1001));
        assert!(super::par_map::<usize, usize>(&[], &|_, x| *x).is_empty());
    }
}
