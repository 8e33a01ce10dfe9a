//! The newest-frame-wins handoff between the DDS thread and the detection worker.
//!
//! A [`Slot`] holds at most one item. [`Slot::put`] replaces whatever is waiting (the replaced
//! item is returned: a dropped frame), so the memory held never grows with the input rate;
//! [`Slot::take`] waits for an item, and returns `None` once the slot is closed and empty.

use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

#[derive(Debug)]
struct State<T> {
    item: Option<T>,
    closed: bool,
}

/// A single-item, newest-wins, blocking handoff (one or more producers, one or more consumers).
#[derive(Debug)]
pub struct Slot<T> {
    state: Mutex<State<T>>,
    ready: Condvar,
}

impl<T> Default for Slot<T> {
    fn default() -> Self {
        Slot {
            state: Mutex::new(State {
                item: None,
                closed: false,
            }),
            ready: Condvar::new(),
        }
    }
}

/// What [`Slot::take`] returned.
#[derive(Debug, PartialEq, Eq)]
pub enum Take<T> {
    /// The newest item.
    Item(T),
    /// Nothing arrived within the timeout.
    Empty,
    /// The slot is closed and empty: the consumer should stop.
    Closed,
}

impl<T> Slot<T> {
    /// An empty, open slot.
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> MutexGuard<'_, State<T>> {
        // A panicking holder leaves a consistent `Option`: keep going with it.
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Puts `item` in the slot and returns the item it replaced (never taken: dropped). After
    /// [`close`](Self::close), `item` itself is returned.
    pub fn put(&self, item: T) -> Option<T> {
        let mut s = self.lock();
        if s.closed {
            return Some(item);
        }
        let old = s.item.replace(item);
        drop(s);
        self.ready.notify_one();
        old
    }

    /// Takes the waiting item, waiting up to `timeout` for one.
    pub fn take(&self, timeout: Duration) -> Take<T> {
        let s = self.lock();
        let (mut s, _) = self
            .ready
            .wait_timeout_while(s, timeout, |s| s.item.is_none() && !s.closed)
            .unwrap_or_else(PoisonError::into_inner);
        match s.item.take() {
            Some(item) => Take::Item(item),
            None if s.closed => Take::Closed,
            None => Take::Empty,
        }
    }

    /// Closes the slot: later puts are refused, consumers get [`Take::Closed`] once the waiting
    /// item (if any) is taken. Returns whether an item was still waiting.
    pub fn close(&self) -> bool {
        let mut s = self.lock();
        s.closed = true;
        let pending = s.item.is_some();
        drop(s);
        self.ready.notify_all();
        pending
    }

    /// Whether an item is waiting.
    pub fn is_full(&self) -> bool {
        self.lock().item.is_some()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;
    use std::sync::Arc;

    #[test]
    fn newest_wins_and_the_replaced_item_is_returned() {
        let s = Slot::new();
        assert_eq!(s.put(1), None);
        assert_eq!(s.put(2), Some(1));
        assert_eq!(s.take(Duration::ZERO), Take::Item(2));
        assert_eq!(s.take(Duration::ZERO), Take::Empty);
    }

    #[test]
    fn close_drains_then_reports_closed_and_refuses_puts() {
        let s = Slot::new();
        s.put("a");
        assert!(s.close());
        assert_eq!(s.put("b"), Some("b"));
        assert_eq!(s.take(Duration::ZERO), Take::Item("a"));
        assert_eq!(s.take(Duration::from_secs(5)), Take::Closed);
    }

    #[test]
    fn a_waiting_consumer_is_woken_by_put_and_by_close() {
        let s = Arc::new(Slot::new());
        let c = Arc::clone(&s);
        let consumer = std::thread::spawn(move || {
            let mut got = Vec::new();
            loop {
                match c.take(Duration::from_secs(60)) {
                    Take::Item(v) => got.push(v),
                    Take::Empty => {}
                    Take::Closed => return got,
                }
            }
        });
        // Whatever the interleaving, every item is either taken or returned as dropped.
        let mut dropped = Vec::new();
        for i in 0..100 {
            dropped.extend(s.put(i));
        }
        s.close();
        let mut got = consumer.join().unwrap();
        assert!(got.windows(2).all(|w| w[0] < w[1]), "taken in order");
        got.extend(dropped);
        got.sort_unstable();
        assert_eq!(got, (0..100).collect::<Vec<_>>());
    }

    #[derive(Debug, Clone)]
    enum Op {
        Put,
        Take,
    }

    proptest! {
        /// Single-threaded model: a take always yields the newest put since the previous take,
        /// every put is either taken, dropped (returned by a later put) or still waiting, and
        /// at most one item is ever held.
        #[test]
        fn behaves_as_a_one_item_newest_wins_buffer(ops in proptest::collection::vec(
            prop_oneof![Just(Op::Put), Just(Op::Take)], 0..200)) {
            let s = Slot::new();
            let (mut next, mut taken, mut dropped) = (0u32, 0usize, 0usize);
            let mut model: Option<u32> = None;
            for op in ops {
                match op {
                    Op::Put => {
                        let old = s.put(next);
                        prop_assert_eq!(old, model.replace(next));
                        dropped += usize::from(old.is_some());
                        next += 1;
                    }
                    Op::Take => match s.take(Duration::ZERO) {
                        Take::Item(v) => {
                            prop_assert_eq!(Some(v), model.take());
                            prop_assert_eq!(v + 1, next, "the newest put");
                            taken += 1;
                        }
                        Take::Empty => prop_assert!(model.is_none()),
                        Take::Closed => prop_assert!(false, "never closed"),
                    },
                }
                prop_assert_eq!(s.is_full(), model.is_some());
            }
            let waiting = usize::from(model.is_some());
            prop_assert_eq!(taken + dropped + waiting, next as usize);
        }
    }
}
