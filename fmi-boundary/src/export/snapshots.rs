//! The FMU states an instance handed out (fmi2GetFMUstate, fmi3GetFMUState, and their
//! deserialization), for both API versions: `S` is the version's machine state. A state
//! pointer is only ever followed if this store made it and has not freed it.

use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

use super::state::MachineState;

/// The layout of a serialized FMU state (fmi2SerializeFMUstate): raised whenever the
/// snapshot's fields change, so that an old state is refused with a message instead of
/// being misread.
pub const SNAPSHOT_FORMAT: u32 = 1;

/// The part of a serialized state read before the rest, to refuse other formats clearly.
#[derive(Deserialize)]
pub(crate) struct SnapshotHeader {
    pub(crate) format_version: Option<u32>,
    /// the GUID (FMI 2.0) or instantiationToken (FMI 3.0) of the instance that saved it
    #[serde(default)]
    pub(crate) guid: Option<String>,
}

/// What fmi2GetFMUstate saves: the model (with its learning memory) and the
/// instance's time and state.
/// The FMI 3.0 layer saves the same, with its own machine state `S`.
#[derive(Clone, Serialize, Deserialize)]
#[serde(bound = "M: Model, S: Serialize + serde::de::DeserializeOwned")]
pub(crate) struct Snapshot<M: Model, S = MachineState> {
    /// [`SNAPSHOT_FORMAT`]: a serialized state of another layout is refused by name
    pub(crate) format_version: u32,
    pub(crate) guid: String,
    pub(crate) model: M,
    pub(crate) time: f64,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) machine_state: S,
    pub(crate) terminate_requested: bool,
}

use super::pointers::{slice, slice_mut};
use serde::de::DeserializeOwned;
use std::ffi::c_void;

/// The states of one instance, by address; all freed with the store.
pub(crate) struct Snapshots<M: Model, S> {
    live: HashSet<usize>,
    _types: std::marker::PhantomData<fn() -> Snapshot<M, S>>,
}

impl<M: Model, S: Serialize + DeserializeOwned> Snapshots<M, S> {
    pub(crate) fn new() -> Self {
        Snapshots {
            live: HashSet::new(),
            _types: std::marker::PhantomData,
        }
    }

    /// Keep `snapshot`: in place of the state at `existing` when that is one of ours
    /// (the standard lets an importer reuse a state), else in a new one. Returns its
    /// address.
    pub(crate) fn keep(&mut self, existing: usize, snapshot: Snapshot<M, S>) -> usize {
        if existing != 0 && self.live.contains(&existing) {
            // SAFETY: a live address of this store holds a boxed Snapshot<M, S>
            unsafe { *(existing as *mut Snapshot<M, S>) = snapshot };
            existing
        } else {
            let pointer = Box::into_raw(Box::new(snapshot)) as usize;
            self.live.insert(pointer);
            pointer
        }
    }

    /// The state at `address`, if this store holds it.
    pub(crate) fn get(&self, address: usize, function: &str) -> Result<&Snapshot<M, S>, String> {
        if address == 0 || !self.live.contains(&address) {
            return Err(format!(
                "{function}: the FMU state was not created by this instance or was already freed"
            ));
        }
        // SAFETY: as in `keep`
        Ok(unsafe { &*(address as *const Snapshot<M, S>) })
    }

    /// Free the state at `address`.
    pub(crate) fn free(&mut self, address: usize, function: &str) -> Result<(), String> {
        self.get(address, function)?;
        self.live.remove(&address);
        // SAFETY: as in `keep`, and removed from the store first, so freed once
        drop(unsafe { Box::from_raw(address as *mut Snapshot<M, S>) });
        Ok(())
    }

    /// The state at `address`, serialized.
    pub(crate) fn serialize(&self, address: usize, function: &str) -> Result<Vec<u8>, String> {
        serde_json::to_vec(self.get(address, function)?).map_err(|e| format!("{function}: {e}"))
    }

    /// A serialized state read back: its format version and identity (the GUID or
    /// instantiationToken `identity`) checked before the rest is read, and a state of
    /// this model's other API (`other`: its identity and what to say) refused by name.
    pub(crate) fn deserialize(
        bytes: &[u8],
        function: &str,
        identity: &str,
        other: (&str, &str),
    ) -> Result<Snapshot<M, S>, String> {
        let not_ours = |e: serde_json::Error| {
            format!("{function}: not a serialized {} state: {e}", M::MODEL_NAME)
        };
        let header: SnapshotHeader = serde_json::from_slice(bytes).map_err(not_ours)?;
        if header.format_version != Some(SNAPSHOT_FORMAT) {
            return Err(format!(
                "{function}: the serialized state has format version {}, this FMU reads version {SNAPSHOT_FORMAT}",
                header
                    .format_version
                    .map_or("(none)".to_string(), |v| v.to_string())
            ));
        }
        match header.guid.as_deref() {
            Some(g) if g == identity => {}
            Some(g) if g == other.0 => return Err(format!("{function}: {}", other.1)),
            g => {
                return Err(format!(
                    "{function}: the state belongs to {}, expected {identity}",
                    g.unwrap_or("(no identity)")
                ));
            }
        }
        serde_json::from_slice(bytes).map_err(not_ours)
    }
}

/// The names an API version gives its FMU-state functions and its state, for the
/// store's messages.
pub(crate) struct StateFunctions {
    pub(crate) get: &'static str,
    pub(crate) free: &'static str,
    pub(crate) size: &'static str,
    pub(crate) serialize: &'static str,
    pub(crate) deserialize: &'static str,
    /// what the standard calls the state: "FMUstate" (FMI 2.0), "FMUState" (FMI 3.0)
    pub(crate) state: &'static str,
}

pub(crate) const FMI2_STATE_FUNCTIONS: StateFunctions = StateFunctions {
    get: "fmi2GetFMUstate",
    free: "fmi2FreeFMUstate",
    size: "fmi2SerializedFMUstateSize",
    serialize: "fmi2SerializeFMUstate",
    deserialize: "fmi2DeSerializeFMUstate",
    state: "FMUstate",
};

pub(crate) const FMI3_STATE_FUNCTIONS: StateFunctions = StateFunctions {
    get: "fmi3GetFMUState",
    free: "fmi3FreeFMUState",
    size: "fmi3SerializedFMUStateSize",
    serialize: "fmi3SerializeFMUState",
    deserialize: "fmi3DeserializeFMUState",
    state: "FMUState",
};

/// The FMU-state calls of both API versions over the store, each with its null-pointer
/// and buffer checks (an FMU state is a `void*` in both; the functions' names come from
/// `names`).
impl<M: Model, S: Serialize + DeserializeOwned> Snapshots<M, S> {
    /// fmi2GetFMUstate, fmi3GetFMUState: `snapshot` kept at `*state` (in place of the
    /// state there when it is one of ours).
    ///
    /// # Safety
    /// `state` is null or points to a state pointer.
    pub(crate) unsafe fn get_state(
        &mut self,
        state: *mut *mut c_void,
        snapshot: Snapshot<M, S>,
        names: &StateFunctions,
    ) -> Result<(), String> {
        if state.is_null() {
            return Err(format!("{}: {} is a null pointer", names.get, names.state));
        }
        let address = self.keep(unsafe { *state } as usize, snapshot);
        unsafe { *state = address as *mut c_void };
        Ok(())
    }

    /// fmi2FreeFMUstate, fmi3FreeFMUState: a null pointer, or a pointer to null, frees
    /// nothing; `*state` is null afterwards.
    ///
    /// # Safety
    /// `state` is null or points to a state pointer.
    pub(crate) unsafe fn free_state(
        &mut self,
        state: *mut *mut c_void,
        names: &StateFunctions,
    ) -> Result<(), String> {
        if state.is_null() || unsafe { *state }.is_null() {
            return Ok(());
        }
        self.free(unsafe { *state } as usize, names.free)?;
        unsafe { *state = std::ptr::null_mut() };
        Ok(())
    }

    /// fmi2SerializedFMUstateSize, fmi3SerializedFMUStateSize.
    ///
    /// # Safety
    /// `size` is null or points to a `size_t`.
    pub(crate) unsafe fn serialized_size(
        &self,
        state: *mut c_void,
        size: *mut usize,
        names: &StateFunctions,
    ) -> Result<(), String> {
        if size.is_null() {
            return Err(format!("{}: size is a null pointer", names.size));
        }
        let bytes = self.serialize(state as usize, names.size)?;
        unsafe { *size = bytes.len() };
        Ok(())
    }

    /// fmi2SerializeFMUstate, fmi3SerializeFMUState: into a buffer of `size` bytes,
    /// refused when it is smaller than the state.
    ///
    /// # Safety
    /// `buffer` is null or holds `size` bytes.
    pub(crate) unsafe fn serialize_into(
        &self,
        state: *mut c_void,
        buffer: *mut u8,
        size: usize,
        names: &StateFunctions,
    ) -> Result<(), String> {
        let bytes = self.serialize(state as usize, names.serialize)?;
        if size < bytes.len() {
            return Err(format!(
                "{}: expected a buffer of at least {} bytes but size was {size}",
                names.serialize,
                bytes.len()
            ));
        }
        let out = unsafe { slice_mut(buffer, bytes.len(), "serializedState") }?;
        out.copy_from_slice(&bytes);
        Ok(())
    }

    /// fmi2DeSerializeFMUstate, fmi3DeserializeFMUState: the `size` bytes at `buffer`
    /// read back ([`Snapshots::deserialize`]) and kept at `*state`.
    ///
    /// # Safety
    /// `buffer` is null or holds `size` bytes; `state` is null or points to a state
    /// pointer.
    pub(crate) unsafe fn deserialize_state(
        &mut self,
        buffer: *const u8,
        size: usize,
        state: *mut *mut c_void,
        names: &StateFunctions,
        identity: &str,
        other: (&str, &str),
    ) -> Result<(), String> {
        if state.is_null() {
            return Err(format!(
                "{}: {} is a null pointer",
                names.deserialize, names.state
            ));
        }
        let bytes = unsafe { slice(buffer, size, "serializedState") }?;
        let snapshot = Self::deserialize(bytes, names.deserialize, identity, other)?;
        let address = self.keep(unsafe { *state } as usize, snapshot);
        unsafe { *state = address as *mut c_void };
        Ok(())
    }
}

impl<M: Model, S> Drop for Snapshots<M, S> {
    fn drop(&mut self) {
        for address in self.live.drain() {
            // SAFETY: as in `keep`; each live address is freed once, here
            drop(unsafe { Box::from_raw(address as *mut Snapshot<M, S>) });
        }
    }
}
