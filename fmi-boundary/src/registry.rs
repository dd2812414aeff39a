//! The live instances of this shared library, so that a freed, foreign or null
//! component pointer is refused instead of dereferenced, and a double fmi2FreeInstance
//! frees once. Lock-free: every fmi2* call checks it, so a lookup is a few atomic
//! loads near the address's home slot. Holds addresses only: no model state is shared.

use std::sync::atomic::{AtomicUsize, Ordering};

const SLOTS: usize = 4096;

static LIVE: [AtomicUsize; SLOTS] = [const { AtomicUsize::new(0) }; SLOTS];

#[inline]
fn home(address: usize) -> usize {
    ((address as u64 >> 4).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 52) as usize % SLOTS
}

fn probe(address: usize) -> impl Iterator<Item = &'static AtomicUsize> {
    let start = home(address);
    (0..SLOTS).map(move |k| &LIVE[(start + k) % SLOTS])
}

/// Register a new instance; false when 4096 instances are already live.
pub fn insert(address: usize) -> bool {
    address != 0
        && probe(address).any(|slot| {
            slot.compare_exchange(0, address, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
        })
}

/// Whether `address` is live: one load where no two live instances share a home slot
/// (the usual case), the probe sequence otherwise.
#[inline]
pub fn contains(address: usize) -> bool {
    address != 0
        && (LIVE[home(address)].load(Ordering::Acquire) == address
            || probe(address).any(|slot| slot.load(Ordering::Acquire) == address))
}

/// Unregister; true exactly once per registered address.
pub fn remove(address: usize) -> bool {
    address != 0
        && probe(address).any(|slot| {
            slot.compare_exchange(address, 0, Ordering::AcqRel, Ordering::Acquire)
                .is_ok()
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn insert_contains_remove_once() {
        let a = 0x7f00_1234_5670usize;
        assert!(!contains(a));
        assert!(insert(a));
        assert!(contains(a));
        assert!(remove(a));
        assert!(!remove(a));
        assert!(!contains(a));
        assert!(!contains(0));
    }
}
