//! The model side of the boundary: a trait and a variable table, no C types.

use serde::{Serialize, de::DeserializeOwned};

/// The causality of a variable (the models here use the first four and, in FMI 3.0
/// only, a structural parameter; an importer meets all seven).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
    /// FMI 3.0: a parameter that sets the size of array variables (their Dimension)
    StructuralParameter,
}

/// FMI 2.0 variability of a scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Causality {
    /// The name in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
            Causality::StructuralParameter => "structuralParameter",
        }
    }

    pub fn parse(text: &str) -> Option<Causality> {
        [
            Causality::Parameter,
            Causality::CalculatedParameter,
            Causality::Input,
            Causality::Output,
            Causality::Local,
            Causality::Independent,
            Causality::StructuralParameter,
        ]
        .into_iter()
        .find(|c| c.name() == text)
    }
}

impl Variability {
    /// The name in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }

    pub fn parse(text: &str) -> Option<Variability> {
        [
            Variability::Constant,
            Variability::Fixed,
            Variability::Tunable,
            Variability::Discrete,
            Variability::Continuous,
        ]
        .into_iter()
        .find(|v| v.name() == text)
    }
}

impl std::fmt::Display for Causality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::fmt::Display for Variability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a variable is read and written, by type. Getters compute calculated values
/// on the fly from the model, so they are never stale. A Real that is a plain field of
/// the model also has its [`Field`] (`real_field!`, `real_output!` and `real_element!`
/// give both from one field path), so that fmi2GetReal can read it without a call.
pub enum Access<M> {
    Real {
        get: fn(&M) -> f64,
        set: Option<fn(&mut M, f64)>,
        field: Option<Field<M, f64>>,
    },
    Integer {
        get: fn(&M) -> i32,
        set: Option<fn(&mut M, i32)>,
    },
    Boolean {
        get: fn(&M) -> bool,
        set: Option<fn(&mut M, bool)>,
    },
    /// a String (a parameter such as a serial port's name): fmi2GetString hands out a
    /// copy that stays valid until the instance's next fmi2GetString
    String {
        get: fn(&M) -> &str,
        set: Option<fn(&mut M, &str)>,
    },
    /// FMI 3.0 only: a UInt64 (a structural parameter that sizes arrays)
    UInt64 {
        get: fn(&M) -> u64,
        set: Option<fn(&mut M, u64)>,
    },
    /// FMI 3.0 only: a one-dimensional Float64 array whose size is the value of the
    /// structural parameter named `dimension`; the setter gets exactly that many values
    /// (the layer checks the count first)
    RealArray {
        get: fn(&M) -> &[f64],
        set: Option<fn(&mut M, &[f64])>,
        dimension: &'static str,
    },
}

/// The sign bit set when `value` is not finite: an exponent of all ones (an infinity
/// or a NaN) carries into it when one more is added, any other exponent does not. ORed
/// over many values, this is integer work a compiler can vectorise.
#[inline(always)]
pub fn non_finite_sign(value: f64) -> u64 {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    const ONE: u64 = 1 << 52;
    (value.to_bits() & EXPONENT) + ONE
}

/// Where a field of type `T` sits inside the model `M`: its offset in bytes, as
/// `core::mem::offset_of!` gives it. Reading through it is reading that field.
pub struct Field<M, T> {
    offset: usize,
    _types: std::marker::PhantomData<fn(&M) -> T>,
}

impl<M, T> Clone for Field<M, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M, T> Copy for Field<M, T> {}

impl<M, T> std::fmt::Debug for Field<M, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Field({})", self.offset)
    }
}

impl<M, T> Field<M, T> {
    /// No field: in a table by value reference, where no variable of the type has it.
    pub(crate) const NONE: Field<M, T> = Field {
        offset: usize::MAX,
        _types: std::marker::PhantomData,
    };

    pub(crate) fn is_none(self) -> bool {
        self.offset == usize::MAX
    }
}

impl<M, T: Copy> Field<M, T> {
    /// # Safety
    /// `offset` must be `core::mem::offset_of!(M, path)` of a field of type `T` (the
    /// macros of this module pass the same path to a getter closure, which the compiler
    /// checks to return a `T`).
    pub const unsafe fn new(offset: usize) -> Field<M, T> {
        Field {
            offset,
            _types: std::marker::PhantomData,
        }
    }

    /// The field's value in `model`.
    #[inline(always)]
    pub fn read(self, model: &M) -> T {
        // SAFETY: by the contract of `new`, a `T` field of the `M` behind a live
        // reference: aligned, initialised and valid for reads
        unsafe {
            (model as *const M)
                .cast::<u8>()
                .add(self.offset)
                .cast::<T>()
                .read()
        }
    }
}

/// The FMI 2.0 type of a scalar variable: the one enum for it across the project (the
/// models' variable tables use Real, Integer and Boolean; an importer meets all five).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VariableType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

impl VariableType {
    pub fn name(self) -> &'static str {
        match self {
            VariableType::Real => "Real",
            VariableType::Integer => "Integer",
            VariableType::Boolean => "Boolean",
            VariableType::String => "String",
            VariableType::Enumeration => "Enumeration",
        }
    }
}

/// One row of a model's variable table.
pub struct Variable<M> {
    pub name: &'static str,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub description: &'static str,
    pub unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// For outputs: the names of the inputs the output depends on directly at the
    /// same communication point (ModelStructure/Outputs dependencies).
    pub depends_on: &'static [&'static str],
    pub access: Access<M>,
    /// The value reference in FMI 3.0, where it differs from `value_reference`: FMI 3.0
    /// wants value references unique over all types, FMI 2.0 only within a type.
    pub fmi3_value_reference: Option<u32>,
}

impl<M> Variable<M> {
    /// The FMI 2.0 type (for the FMI 3.0-only rows, the type they are read as:
    /// a UInt64 as an Integer, an array as Reals).
    pub fn base_type(&self) -> VariableType {
        match self.access {
            Access::Real { .. } | Access::RealArray { .. } => VariableType::Real,
            Access::Integer { .. } | Access::UInt64 { .. } => VariableType::Integer,
            Access::Boolean { .. } => VariableType::Boolean,
            Access::String { .. } => VariableType::String,
        }
    }

    /// The FMI 3.0 type element: Float64, Int32, Boolean, String or UInt64.
    pub fn fmi3_type(&self) -> &'static str {
        match self.access {
            Access::Real { .. } | Access::RealArray { .. } => "Float64",
            Access::Integer { .. } => "Int32",
            Access::Boolean { .. } => "Boolean",
            Access::String { .. } => "String",
            Access::UInt64 { .. } => "UInt64",
        }
    }

    /// The value reference in FMI 3.0.
    pub fn fmi3_vr(&self) -> u32 {
        self.fmi3_value_reference.unwrap_or(self.value_reference)
    }

    /// A row that exists in FMI 3.0 only (arrays, UInt64, structural parameters): the
    /// FMI 2.0 modelDescription and export layer leave it out.
    pub fn fmi3_only(&self) -> bool {
        matches!(
            self.access,
            Access::UInt64 { .. } | Access::RealArray { .. }
        ) || self.causality == Causality::StructuralParameter
    }

    /// The structural parameter that sizes this array variable, if it is one.
    pub fn dimension(&self) -> Option<&'static str> {
        match self.access {
            Access::RealArray { dimension, .. } => Some(dimension),
            _ => None,
        }
    }

    /// Whether the variable has a start value in the modelDescription (parameters,
    /// structural parameters and inputs have one, calculated variables do not).
    pub fn has_start(&self) -> bool {
        matches!(
            self.causality,
            Causality::Parameter | Causality::Input | Causality::StructuralParameter
        )
    }

    /// Whether the table gives the variable a setter.
    pub fn settable(&self) -> bool {
        match self.access {
            Access::Real { set, .. } => set.is_some(),
            Access::Integer { set, .. } => set.is_some(),
            Access::Boolean { set, .. } => set.is_some(),
            Access::String { set, .. } => set.is_some(),
            Access::UInt64 { set, .. } => set.is_some(),
            Access::RealArray { set, .. } => set.is_some(),
        }
    }
}

/// The FMI 2.0 rows of a table: every row but the FMI 3.0-only ones.
pub fn fmi2_variables<M>(
    variables: &'static [Variable<M>],
) -> impl Iterator<Item = &'static Variable<M>> {
    variables.iter().filter(|v| !v.fmi3_only())
}

/// A unit used by the variable table, with its SI base-unit exponents
/// (kg, m, s, A, K, mol, cd, rad), for UnitDefinitions.
pub struct Unit {
    pub name: &'static str,
    pub exponents: [(&'static str, i32); 8],
    /// value in the base units = factor x value in this unit (ms: 0.001)
    pub factor: f64,
    /// A display unit a tool may show values in: (name, factor), value in the display
    /// unit = factor x value in this unit (rad: ("deg", 180/pi)). Written to the FMI 3.0
    /// modelDescription (the FMI 2.0 one is kept as it was).
    pub display: Option<(&'static str, f64)>,
}

impl Unit {
    /// The unit `factor` times its base units (`Unit::new("ms", 0, 0, 1, 0).scaled(1e-3)`).
    pub const fn scaled(mut self, factor: f64) -> Unit {
        self.factor = factor;
        self
    }

    /// The unit with the ampere to the power `a` (mA: `.with_ampere(1).scaled(1e-3)`).
    pub const fn with_ampere(mut self, a: i32) -> Unit {
        self.exponents[3].1 = a;
        self
    }

    /// The unit with a display unit (`.displayed_as("deg", 180.0 / PI)`).
    pub const fn displayed_as(mut self, name: &'static str, factor: f64) -> Unit {
        self.display = Some((name, factor));
        self
    }

    pub const fn new(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
        Unit {
            factor: 1.0,
            display: None,
            name,
            exponents: [
                ("kg", kg),
                ("m", m),
                ("s", s),
                ("A", 0),
                ("K", 0),
                ("mol", 0),
                ("cd", 0),
                ("rad", rad),
            ],
        }
    }
}

/// A number for a message or a CSV cell: whole numbers of moderate size without a
/// fraction, the rest in Rust's shortest round-trip form (1e300, not three hundred
/// digits; 1e-9, not 0.000000001).
pub fn short_number(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else {
        format!("{x:?}")
    }
}

/// The FNV-1a 64-bit offset basis: the start of [`fnv1a`].
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a over `bytes`, continuing from `hash`: a stable, dependency-free hash for
/// identities (the GUID, a sweep's fingerprint), not for security.
pub fn fnv1a(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// Outcome of a failed communication step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// fmi2Discard: the step could not be completed; `terminate` asks the master to stop.
    Discard { message: String, terminate: bool },
    /// fmi2Error: the instance cannot go on.
    Error(String),
}

/// Messages a model wants logged: events under the `logEvents` category (when that
/// logging is on), warnings under `logStatusWarning` always.
#[derive(Default)]
pub struct Events {
    pub enabled: bool,
    pub messages: Vec<String>,
    pub warnings: Vec<String>,
}

impl Events {
    /// Log a warning (status Warning, category `logStatusWarning`) whether or not event
    /// logging is on: something the user must hear of, such as a safety stop. The step
    /// itself still returns OK.
    pub fn warn(&mut self, message: String) {
        self.warnings.push(message);
    }

    /// Log a message; the closure is only called when event logging is on, so the hot
    /// path pays no formatting cost.
    pub fn log(&mut self, message: impl FnOnce() -> String) {
        if self.enabled {
            self.messages.push(message());
        }
    }
}

/// Default experiment written to the modelDescription.
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub step_size: f64,
}

/// A co-simulation model in plain Rust. `Default` is the state after fmi2Instantiate
/// and fmi2Reset; it also supplies the start values in the modelDescription.
pub trait Model: Default + Clone + Serialize + DeserializeOwned + Send + 'static {
    const MODEL_NAME: &'static str;
    const MODEL_IDENTIFIER: &'static str;
    const DESCRIPTION: &'static str;
    /// The FMU can take communication steps of any size.
    const VARIABLE_STEP: bool;

    fn variables() -> &'static [Variable<Self>];
    fn units() -> &'static [Unit];
    fn default_experiment() -> DefaultExperiment;

    /// fmi2ExitInitializationMode: check every parameter and prepare the step.
    /// The message names the offending parameter and what was expected.
    fn exit_initialization(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), String>;

    /// fmi2DoStep from `time` over `step` (already checked: finite, > 0, continuing
    /// the previous communication point).
    fn do_step(&mut self, time: f64, step: f64, events: &mut Events) -> Result<(), StepError>;

    /// FMI 3.0: the value reference of the independent variable `time` that every FMI
    /// 3.0 modelDescription declares (it must not be used by the table).
    const TIME_VALUE_REFERENCE: u32 = 999_999;

    /// Called when the instance enters the error state (for example after a
    /// non-finite input): put the outputs into a safe state.
    fn fail_safe(&mut self) {}

    /// Compute the outputs for the current inputs, parameters and state, so that the
    /// getters only read them. Never called directly: [`Fresh`] calls it before the
    /// first read or step after any change, so no caller can forget it.
    fn refresh(&mut self) {}

    /// Called after fmi2Set* changed a parameter before fmi2ExitInitializationMode,
    /// before [`Model::refresh`]: a model whose outputs derive from its parameters
    /// (through state built at initialisation) updates them here, so that outputs read
    /// in Initialization Mode reflect the parameters just set.
    fn parameters_changed(&mut self) {}

    /// Called by fmi2SetFMUstate after the state is restored: a model rebuilds here what
    /// its state does not carry (matrices derived from its parameters), so that no
    /// fmi2DoStep after a restore pays for it.
    fn state_restored(&mut self) {}

    /// fmi2Terminate, fmi2Reset and fmi2FreeInstance: release what lies outside the
    /// model (a device is stopped, its port closed) before the instance moves on.
    fn release(&mut self) {}
}

/// A model whose outputs are always those of its current inputs, parameters and state:
/// every change goes through [`Fresh::change`] (or a step), and [`Model::refresh`] runs
/// before the next read or step that follows one, once. The FMI export layer holds its
/// model this way, and so should any in-process caller.
#[derive(Debug, Clone)]
pub struct Fresh<M: Model> {
    model: M,
    stale: bool,
}

impl<M: Model> Fresh<M> {
    pub fn new(model: M) -> Fresh<M> {
        Fresh { model, stale: true }
    }

    /// The model with its outputs up to date.
    pub fn read(&mut self) -> &M {
        if self.stale {
            self.model.refresh();
            self.stale = false;
        }
        &self.model
    }

    /// Change inputs, parameters or state; the outputs are recomputed before the next
    /// read or step.
    pub fn change<R>(&mut self, f: impl FnOnce(&mut M) -> R) -> R {
        self.stale = true;
        f(&mut self.model)
    }

    /// A step from the outputs at `time` (computed first if a change left them stale).
    pub fn do_step(&mut self, time: f64, step: f64, events: &mut Events) -> Result<(), StepError> {
        self.read();
        self.stale = true;
        self.model.do_step(time, step, events)
    }

    /// The model as it is, outputs possibly stale (for snapshots of its state).
    pub fn state(&self) -> &M {
        &self.model
    }
}

/// Builders for the rows of a variable table (usable in a `static`).
impl<M> Variable<M> {
    const fn row(
        name: &'static str,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        description: &'static str,
        access: Access<M>,
    ) -> Self {
        Variable {
            name,
            value_reference,
            causality,
            variability,
            description,
            unit: None,
            min: None,
            max: None,
            depends_on: &[],
            access,
            fmi3_value_reference: None,
        }
    }

    /// A fixed parameter (initial exact, start from the model's default).
    pub const fn parameter(
        name: &'static str,
        value_reference: u32,
        description: &'static str,
        access: Access<M>,
    ) -> Self {
        Self::row(
            name,
            value_reference,
            Causality::Parameter,
            Variability::Fixed,
            description,
            access,
        )
    }

    /// A fixed calculated parameter (initial calculated): read only.
    pub const fn calculated_parameter(
        name: &'static str,
        value_reference: u32,
        description: &'static str,
        access: Access<M>,
    ) -> Self {
        Self::row(
            name,
            value_reference,
            Causality::CalculatedParameter,
            Variability::Fixed,
            description,
            access,
        )
    }

    pub const fn input(
        name: &'static str,
        value_reference: u32,
        variability: Variability,
        description: &'static str,
        access: Access<M>,
    ) -> Self {
        Self::row(
            name,
            value_reference,
            Causality::Input,
            variability,
            description,
            access,
        )
    }

    /// An output (initial calculated); by default it depends on no input directly.
    pub const fn output(
        name: &'static str,
        value_reference: u32,
        variability: Variability,
        description: &'static str,
        access: Access<M>,
    ) -> Self {
        Self::row(
            name,
            value_reference,
            Causality::Output,
            variability,
            description,
            access,
        )
    }

    pub const fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }

    pub const fn range(mut self, min: Option<f64>, max: Option<f64>) -> Self {
        self.min = min;
        self.max = max;
        self
    }

    /// FMI 3.0: a structural parameter (fixed, initial exact) that sizes arrays.
    pub const fn structural_parameter(
        name: &'static str,
        value_reference: u32,
        description: &'static str,
        access: Access<M>,
    ) -> Self {
        Self::row(
            name,
            value_reference,
            Causality::StructuralParameter,
            Variability::Fixed,
            description,
            access,
        )
    }

    /// The value reference in FMI 3.0, where the FMI 2.0 one is shared with a variable
    /// of another type.
    pub const fn fmi3_value_reference(mut self, value_reference: u32) -> Self {
        self.fmi3_value_reference = Some(value_reference);
        self
    }

    /// The inputs this output depends on directly at the same communication point.
    pub const fn depends_on(mut self, inputs: &'static [&'static str]) -> Self {
        self.depends_on = inputs;
        self
    }
}

/// Read-write access to a Real field of the model: `real_field!(Model, path.to.field)`.
#[macro_export]
macro_rules! real_field {
    ($model:ty, $($field:ident).+) => {
        $crate::model::Access::Real {
            get: |m: &$model| m.$($field).+,
            set: Some(|m: &mut $model, v| m.$($field).+ = v),
            // SAFETY: the offset of the field whose type the getter above checks
            field: Some(unsafe { $crate::model::Field::new(::core::mem::offset_of!($model, $($field).+)) }),
        }
    };
}

/// Read-write access to an Integer field of the model.
#[macro_export]
macro_rules! integer_field {
    ($model:ty, $($field:ident).+) => {
        $crate::model::Access::Integer { get: |m: &$model| m.$($field).+, set: Some(|m: &mut $model, v| m.$($field).+ = v) }
    };
}

/// Read-write access to a Boolean field of the model.
#[macro_export]
macro_rules! boolean_field {
    ($model:ty, $($field:ident).+) => {
        $crate::model::Access::Boolean { get: |m: &$model| m.$($field).+, set: Some(|m: &mut $model, v| m.$($field).+ = v) }
    };
}

/// Read-only access to a Real field of the model (an output kept in a field, such as a
/// cache that [`Model::refresh`] fills): `real_output!(Model, path.to.field)`.
#[macro_export]
macro_rules! real_output {
    ($model:ty, $($field:tt).+) => {
        $crate::model::Access::Real {
            get: |m: &$model| m.$($field).+,
            set: None,
            // SAFETY: the offset of the field whose type the getter above checks
            field: Some(unsafe { $crate::model::Field::new(::core::mem::offset_of!($model, $($field).+)) }),
        }
    };
}

/// Read-only access to an element of a Real array field of the model:
/// `real_element!(Model, field: [f64; N], INDEX)`; the type is checked, and so is the index
/// (at compile time).
#[macro_export]
macro_rules! real_element {
    ($model:ty, $field:ident : [f64; $n:expr], $index:expr) => {
        $crate::model::Access::Real {
            get: |m: &$model| {
                // by value: no deref coercion, so only an array field itself compiles
                let array: [f64; $n] = m.$field;
                array[$index]
            },
            set: None,
            // SAFETY: the field is a [f64; $n] (the getter above checks it, without a
            // deref) and the index is within it (the assertion below), so this is the
            // offset of an f64
            field: Some(unsafe {
                const { assert!($index < $n) };
                $crate::model::Field::new(
                    ::core::mem::offset_of!($model, $field)
                        + $index * ::core::mem::size_of::<f64>(),
                )
            }),
        }
    };
}
