//! Items done by a fixed set of workers, each with its own state (a
//! simulator, say): every worker takes the next item until none is left,
//! and the first error stops the queue.

use std::sync::Mutex;

/// Does every item of `items` with `job`, on one thread per element of
/// `workers`; after an error no new item is begun, and the first error is
/// returned once the items in flight are done.
pub fn drain<T, W, E>(
    items: Vec<T>,
    workers: Vec<W>,
    job: impl Fn(&mut W, T) -> Result<(), E> + Sync,
) -> Result<(), E>
where
    T: Send,
    W: Send,
    E: Send,
{
    let queue = Mutex::new(items.into_iter());
    let failure: Mutex<Option<E>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for mut worker in workers {
            let (queue, failure, job) = (&queue, &failure, &job);
            scope.spawn(move || {
                loop {
                    let next = queue.lock().map(|mut q| q.next()).unwrap_or(None);
                    let Some(item) = next else {
                        break;
                    };
                    if let Err(e) = job(&mut worker, item) {
                        if let Ok(mut slot) = failure.lock() {
                            slot.get_or_insert(e);
                        }
                        if let Ok(mut q) = queue.lock() {
                            q.by_ref().for_each(drop);
                        }
                        break;
                    }
                }
            });
        }
    });
    match failure.into_inner() {
        Ok(Some(e)) => Err(e),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn every_item_is_done_once_and_an_error_stops_the_rest() {
        let done = AtomicUsize::new(0);
        let all: Result<(), ()> = drain((0..50).collect(), vec![(), (), ()], |_, _: usize| {
            done.fetch_add(1, Ordering::Relaxed);
            Ok(())
        });
        assert_eq!((all, done.load(Ordering::Relaxed)), (Ok(()), 50));
        let done = AtomicUsize::new(0);
        let stopped = drain((0..50).collect(), vec![0u8], |_, item: usize| {
            done.fetch_add(1, Ordering::Relaxed);
            if item == 3 { Err(item) } else { Ok(()) }
        });
        assert_eq!((stopped, done.load(Ordering::Relaxed)), (Err(3), 4));
    }
}
