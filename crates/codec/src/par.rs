//! Work spread over threads: the encoder codes, the decoder decodes, a
//! batch of blocks at once, and both hand the results back in block order.

use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` of every item, in item order, computed on up to `threads` scoped
/// threads that each take the next item not yet taken (so a slow block does
/// not hold up the others). A panic in `f` is resumed in the caller.
pub(crate) fn map_in_order<T: Sync, U: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> U + Sync,
) -> Vec<U> {
    let next = AtomicUsize::new(0);
    let mut out: Vec<Option<U>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads.min(items.len()))
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(item) = items.get(i) else { break };
                        done.push((i, f(item)));
                    }
                    done
                })
            })
            .collect();
        for w in workers {
            let done = w.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
            for (i, u) in done {
                out[i] = Some(u);
            }
        }
    });
    // Every index was taken by a worker; were one not, it is computed here.
    out.into_iter()
        .zip(items)
        .map(|(u, item)| u.unwrap_or_else(|| f(item)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_as_sequential() {
        let items: Vec<u64> = (0..100).collect();
        for threads in [1, 2, 3, 200] {
            let got = map_in_order(&items, threads, |&x| x * x);
            assert_eq!(got, items.iter().map(|&x| x * x).collect::<Vec<_>>());
        }
        assert!(map_in_order(&[] as &[u8], 4, |&x| x).is_empty());
    }
}
