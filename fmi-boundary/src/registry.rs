//! The live instances of this shared library, so that a freed, foreign or null
//! component pointer is refused instead of dereferenced, and a double fmi2FreeInstance
//! frees once. Lock-free: every fmi2* call checks it, so a lookup is a few atomic
//! loads near the address's home slot. Holds addresses only: no model state is shared.

use std::sync::atomic::{AtomicUsize, Ordering};

const SLOTS: usize = 4096;

/// One table of live addresses. FMI 2.0 and FMI 3.0 instances of one library are kept
/// apart (an fmi2Component handed to an fmi3 function is refused, not misread).
pub struct Registry {
    live: [AtomicUsize; SLOTS],
}

/// The FMI 2.0 instances.
pub static FMI2: Registry = Registry::new();
/// The FMI 3.0 instances.
pub static FMI3: Registry = Registry::new();

#[inline]
fn home(address: usize) -> usize {
    ((address as u64 >> 4).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 52) as usize % SLOTS
}

impl Registry {
    pub const fn new() -> Registry {
        Registry {
            live: [const { AtomicUsize::new(0) }; SLOTS],
        }
    }

    fn probe(&self, address: usize) -> impl Iterator<Item = &AtomicUsize> {
        let start = home(address);
        (0..SLOTS).map(move |k| &self.live[(start + k) % SLOTS])
    }

    /// Register a new instance; false when 4096 instances are already live.
    pub fn insert(&self, address: usize) -> bool {
        address != 0
            && self.probe(address).any(|slot| {
                slot.compare_exchange(0, address, Ordering::AcqRel, Ordering::Acquire)
                    .is_ok()
            })
    }

    /// Whether `address` is live: one load where no two live instances share a home slot
    /// (the usual case), the probe sequence otherwise.
    #[inline]
    pub fn contains(&self, address: usize) -> bool {
        address != 0
            && (self.live[home(address)].load(Ordering::Acquire) == address
                || self
                    .probe(address)
                    .any(|slot| slot.load(Ordering::Acquire) == address))
    }

    /// Unregister; true exactly once per registered address.
    pub fn remove(&self, address: usize) -> bool {
        address != 0
            && self.probe(address).any(|slot| {
                slot.compare_exchange(address, 0, Ordering::AcqRel, Ordering::Acquire)
                    .is_ok()
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn insert_contains_remove_once() {
        let a = 0x7f00_1234_5670usize;
        assert!(!FMI2.contains(a));
        assert!(FMI2.insert(a));
        assert!(FMI2.contains(a));
        // the other version's table does not know it
        assert!(!FMI3.contains(a));
        assert!(FMI2.remove(a));
        assert!(!FMI2.remove(a));
        assert!(!FMI2.contains(a));
        assert!(!FMI2.contains(0));
    }
}
