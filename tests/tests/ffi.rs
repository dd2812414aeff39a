//! Through the real packaged shared libraries: the state machine, bad input, state
//! save/restore and independent instances.

use fmi_boundary::import::{FmuInstance, Status, StepOutcome};
use integration_tests::*;

fn assert_same(a: &[[f64; 4]], b: &[[f64; 4]], what: &str) {
    assert_eq!(a.len(), b.len());
    if let Some(i) = (0..a.len()).find(|i| a[*i] != b[*i]) {
        panic!(
            "{what}: first difference at step {i}: {:?} vs {:?}",
            a[i], b[i]
        );
    }
}

fn messages_text(
    messages: &std::sync::Arc<std::sync::Mutex<Vec<fmi_boundary::import::LogMessage>>>,
) -> String {
    messages
        .lock()
        .unwrap()
        .iter()
        .map(|m| m.message.clone())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn do_step_before_exit_initialization_is_refused() {
    let (mut c, messages) = instantiate("FesController", "c");
    c.setup_experiment(0.0, None).unwrap();
    let e = c.do_step(0.0, 0.05).unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(
        messages_text(&messages).contains("fmi2DoStep may not be called in state Instantiated"),
        "{}",
        messages_text(&messages)
    );
    // FMI 2.0, 2.1.3: after fmi2Error the instance cannot go on; it is in the error
    // state, where only getters, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance work
    assert!(c.enter_initialization_mode().is_err());
    assert!(c.setup_experiment(0.0, None).is_err());
    let mut v = [f64::NAN];
    c.get_real(&[vr::STIMULATION], &mut v).unwrap();
    assert_eq!(v[0], 0.0, "the stimulation is held at 0 in the error state");
    // after fmi2Reset it works again in the right order
    c.reset().unwrap();
    c.setup_experiment(0.0, None).unwrap();
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    assert_eq!(c.do_step(0.0, 0.05).unwrap(), StepOutcome::Completed);
}

#[test]
fn values_outside_the_declared_range_are_refused_without_a_panic() {
    let (mut c, messages) = instantiate("FesController", "c");
    let e = c.set_real(&[vr::MAX_STIMULATION], &[-1.0]).unwrap_err();
    assert_eq!(e.status, Status::Error);
    let text = messages_text(&messages);
    assert!(
        text.contains("fmi2SetReal: maxStimulation = -1 is below its minimum 0"),
        "{text}"
    );
    assert!(!text.contains("panic"), "{text}");
    let (mut c, messages) = instantiate("FesController", "c");
    assert!(c.set_integer(&[vr::MODE], &[3]).is_err());
    assert!(messages_text(&messages).contains("fmi2SetInteger: mode = 3 is above its maximum 2"));
}

#[test]
fn getting_before_initialization_and_setting_outputs_are_refused() {
    let (mut p, messages) = instantiate("FesPlant", "p");
    let mut v = [0.0];
    assert!(p.get_real(&[vr::PLANT_POSITION], &mut v).is_err());
    // the out-of-sequence call left the instance in the error state
    assert!(p.enter_initialization_mode().is_err());
    p.reset().unwrap();
    p.enter_initialization_mode().unwrap();
    let e = p.set_real(&[vr::PLANT_POSITION], &[1.0]).unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(messages_text(&messages).contains("position is a calculated output and cannot be set"));
}

#[test]
fn unknown_value_reference_and_wrong_type_are_refused() {
    let (mut p, messages) = instantiate("FesPlant", "p");
    p.enter_initialization_mode().unwrap();
    let mut v = [0.0];
    assert!(p.get_real(&[999], &mut v).is_err());
    assert!(messages_text(&messages).contains("unknown Real value reference 999"));
    let (mut c, messages) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    let mut i = [0];
    assert!(c.get_integer(&[vr::STIMULATION], &mut i).is_err());
    assert!(
        messages_text(&messages)
            .contains("value reference 10 is a Real variable (stimulation), not Integer"),
        "{}",
        messages_text(&messages)
    );
}

#[test]
fn null_pointers_are_refused() {
    let (c, messages) = instantiate("FesController", "c");
    let (binding, component) = unsafe { c.raw() };
    let get = binding.fmi2GetReal.as_ref().unwrap();
    let set = binding.fmi2SetReal.as_ref().unwrap();
    let step = binding.fmi2DoStep.as_ref().unwrap();
    unsafe {
        assert_eq!(set(component, std::ptr::null(), 2, [1.0, 2.0].as_ptr()), 3);
        assert_eq!(
            get(std::ptr::null_mut(), [0u32].as_ptr(), 1, [0.0].as_mut_ptr()),
            3
        );
        assert_eq!(step(std::ptr::null_mut(), 0.0, 0.05, 0), 3);
    }
    assert!(messages_text(&messages).contains("vr is a null pointer but 2 values were announced"));
}

#[test]
fn a_freed_instance_is_not_dereferenced() {
    let lib = library("FesPlant");
    let (sink, _) = recording_sink();
    let p = FmuInstance::instantiate(lib.clone(), "p", &plant_guid(), "", sink, false).unwrap();
    let (binding, component) = unsafe { p.raw() };
    let (free, step) = (
        *binding.fmi2FreeInstance.as_ref().unwrap(),
        *binding.fmi2DoStep.as_ref().unwrap(),
    );
    unsafe {
        free(component);
        // use after free, double free: refused, no crash
        assert_eq!(step(component, 0.0, 0.05, 0), 3);
        free(component);
    }
    std::mem::forget(p);
}

#[test]
fn wrong_guid_is_refused_with_a_message() {
    let (sink, _) = recording_sink();
    let e = FmuInstance::instantiate(library("FesPlant"), "p", "{not-the-guid}", "", sink, false)
        .err()
        .unwrap();
    let message = e.message.unwrap();
    assert!(
        message.contains(&format!(
            "expected GUID {} but got {{not-the-guid}}",
            plant_guid()
        )),
        "{message}"
    );
}

#[test]
fn guids_are_derived_from_the_model_description() {
    // the GUID in the checked-in modelDescription is the hash of that description
    for (file, guid) in [
        ("FesPlant", plant_guid()),
        ("FesController", controller_guid()),
    ] {
        let xml = std::fs::read_to_string(workspace().join(format!("modelDescription/{file}.xml")))
            .unwrap();
        assert!(xml.contains(&format!("guid=\"{guid}\"")), "{file}: {guid}");
        assert_eq!(guid.len(), 38);
    }
    assert_ne!(plant_guid(), controller_guid());
}

#[test]
fn nan_input_gives_error_and_zero_stimulation() {
    let mut l = Loop::new(1, 0.1);
    for _ in 0..30 {
        l.step();
    }
    let mut s = [0.0];
    l.controller.get_real(&[vr::STIMULATION], &mut s).unwrap();
    assert!(s[0].abs() > 0.0);
    let e = l
        .controller
        .set_real(&[vr::CONTROLLER_POSITION], &[f64::NAN])
        .unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(
        e.message
            .unwrap()
            .contains("position = NaN is not a finite number")
    );
    // in the error state outputs can still be read, and the stimulation is 0
    l.controller.get_real(&[vr::STIMULATION], &mut s).unwrap();
    assert_eq!(s[0], 0.0);
    assert!(l.controller.do_step(30.0 * 0.05, 0.05).is_err());
    // an infinite parameter too
    let (mut p, _) = instantiate("FesPlant", "p");
    p.enter_initialization_mode().unwrap();
    assert!(p.set_real(&[vr::PLANT_K_M2], &[f64::INFINITY]).is_err());
}

#[test]
fn huge_inputs_keep_the_stimulation_bounded_and_finite() {
    let (mut c, _) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    for (n, y) in [1e300, -1e300, 1e308, -f64::MAX, 0.0, 5e307]
        .iter()
        .enumerate()
    {
        c.set_real(
            &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
            &[*y, *y],
        )
        .unwrap();
        let mut s = [0.0];
        c.get_real(&[vr::STIMULATION], &mut s).unwrap();
        assert!(
            s[0].is_finite() && s[0].abs() <= 5.0,
            "stimulation {} for input {y}",
            s[0]
        );
        if c.do_step(n as f64 * 0.05, 0.05).is_err() {
            break;
        }
    }
}

#[test]
fn an_input_without_a_declared_range_refuses_infinities() {
    // velocity declares no min or max: any finite value is taken (see the test above,
    // down to -f64::MAX), an infinity is refused by name like NaN
    for value in [f64::INFINITY, f64::NEG_INFINITY] {
        let (mut c, _) = instantiate("FesController", "c");
        c.enter_initialization_mode().unwrap();
        c.exit_initialization_mode().unwrap();
        c.set_real(&[vr::CONTROLLER_VELOCITY], &[f64::MAX]).unwrap();
        let e = c
            .set_real(&[vr::CONTROLLER_VELOCITY], &[value])
            .unwrap_err();
        let message = e.message.unwrap_or_default();
        assert!(
            message.contains(&format!("velocity = {value} is not a finite number")),
            "{message}"
        );
    }
}

fn exit_error(model: &str, set: impl FnOnce(&mut FmuInstance)) -> String {
    let (mut i, _) = instantiate(model, "i");
    i.enter_initialization_mode().unwrap();
    set(&mut i);
    let e = i.exit_initialization_mode().unwrap_err();
    assert_eq!(e.status, Status::Error);
    e.message.unwrap()
}

#[test]
fn invalid_parameters_are_refused_at_exit_initialization_naming_them() {
    let m = exit_error("FesPlant", |p| {
        p.set_real(&[vr::PLANT_K_M2], &[-1.0]).unwrap()
    });
    assert!(m.contains("total inertia") && m.contains("K_M2"), "{m}");
    let m = exit_error("FesController", |c| {
        c.set_real(&[vr::TRIAL_DURATION], &[0.0]).unwrap()
    });
    assert!(m.contains("parameter trialDuration must be > 0"), "{m}");
    // outside the declared min/max: refused by the setter, before initialisation
    let (mut c, messages) = instantiate("FesController", "c");
    assert!(c.set_real(&[vr::L], &[3.0]).is_err());
    assert!(messages_text(&messages).contains("fmi2SetReal: L = 3 is above its maximum 2"));
    let m = exit_error("FesController", |c| {
        c.set_real(
            &[vr::START_X, vr::START_Y, vr::END_X, vr::END_Y],
            &[0.1, 0.1, 0.1, 0.1],
        )
        .unwrap()
    });
    assert!(m.contains("startX, startY, endX, endY"), "{m}");
    // the per-trial memory is bounded before it is allocated
    let m = exit_error("FesController", |c| {
        c.set_real(&[vr::COMMUNICATION_STEP], &[1e-9]).unwrap()
    });
    assert!(m.contains("at most 1000000 are allowed"), "{m}");
    let m = exit_error("FesController", |c| {
        c.set_real(&[vr::TRIAL_DURATION], &[1e9]).unwrap()
    });
    assert!(
        m.contains("trialDuration = 1000000000") && m.contains("samples per trial"),
        "{m}"
    );
}

/// fmi2DoStep refuses a step size that is zero, negative, infinite or NaN, for either
/// FMU, with the value in the message; the largest finite step passes that check (the
/// plant takes any step).
#[test]
fn do_step_refuses_a_step_size_that_is_not_a_positive_number() {
    for name in ["FesPlant", "FesController"] {
        for h in [0.0, -0.0, -0.05, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            let (mut i, messages) = instantiate(name, "i");
            i.enter_initialization_mode().unwrap();
            i.exit_initialization_mode().unwrap();
            let e = i.do_step(0.0, h).unwrap_err();
            assert_eq!(e.status, Status::Error, "{name}, h = {h}");
            let text = messages_text(&messages);
            assert!(
                text.contains(&format!(
                    "fmi2DoStep: expected communicationStepSize > 0 but was {h}"
                )),
                "{name}, h = {h}: {text}"
            );
        }
    }
    let (mut plant, _) = instantiate("FesPlant", "p");
    plant.enter_initialization_mode().unwrap();
    plant.exit_initialization_mode().unwrap();
    let outcome = plant.do_step(0.0, f64::MAX);
    assert!(
        !matches!(&outcome, Err(e) if e.message.as_deref().unwrap_or("").contains("communicationStepSize > 0")),
        "{outcome:?}"
    );
}

#[test]
fn controller_requires_its_communication_step() {
    let (mut c, _) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    let e = c.do_step(0.0, 0.1).unwrap_err();
    assert!(e.message.unwrap().contains(
        "expected communicationStepSize = 0.05 (parameter communicationStep) but got 0.1"
    ));
    // a step within 1e-9 relative, as masters counting integer nanoseconds pass it
    let (mut c, _) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    let mut t = 0.0;
    for _ in 0..500 {
        assert_eq!(
            c.do_step(t, 0.049999999999999989).unwrap(),
            StepOutcome::Completed
        );
        t += 0.049999999999999989;
    }
    let mut trial = [0];
    c.get_integer(&[vr::TRIAL], &mut trial).unwrap();
    assert_eq!(trial[0], 2, "500 steps of 201 per trial");
}

#[test]
fn saved_state_gives_identical_continuation() {
    let mut original = Loop::new(2, 0.1);
    for _ in 0..301 {
        original.step();
    }
    let plant_state = original.plant.get_state().unwrap();
    let controller_state = original.controller.get_state().unwrap();
    let plant_bytes = original.plant.serialize_state(&plant_state).unwrap();
    let controller_bytes = original
        .controller
        .serialize_state(&controller_state)
        .unwrap();
    let first: Vec<[f64; 4]> = (0..400).map(|_| original.step()).collect();
    // restore in place
    original.plant.set_state(&plant_state).unwrap();
    original.controller.set_state(&controller_state).unwrap();
    original.index = 301;
    let again: Vec<[f64; 4]> = (0..400).map(|_| original.step()).collect();
    assert_same(&first, &again, "restored in place");
    // restore serialized state into fresh instances
    let mut fresh = Loop::new(2, 0.1);
    fresh.restore(&plant_bytes, &controller_bytes, 301);
    let restored: Vec<[f64; 4]> = (0..400).map(|_| fresh.step()).collect();
    assert_same(&first, &restored, "deserialized");
    original.plant.free_state(plant_state).unwrap();
    // garbage is refused
    assert!(
        fresh
            .controller
            .deserialize_state(b"{\"not\": \"a state\"}")
            .is_err()
    );
}

#[test]
fn a_tiring_muscle_and_its_rest_are_part_of_the_saved_state() {
    // the Hill muscle with fatigue behind the linearisation, with rests: fitness, the
    // Hill step and the rest's position in the trial survive get/set and serialisation
    let fitness = |l: &mut Loop| {
        let mut f = [0.0];
        l.plant.get_real(&[4], &mut f).unwrap();
        f[0]
    };
    let mut original = Loop::whole_muscle(1, 0.1);
    // into the rest after trial 1 (201 trial points + 20 rest points)
    for _ in 0..210 {
        original.step();
    }
    let tired = fitness(&mut original);
    assert!(tired < 1.0, "the muscle tired in trial 1: {tired}");
    let plant_bytes = {
        let s = original.plant.get_state().unwrap();
        let b = original.plant.serialize_state(&s).unwrap();
        original.plant.free_state(s).unwrap();
        b
    };
    let controller_bytes = {
        let s = original.controller.get_state().unwrap();
        let b = original.controller.serialize_state(&s).unwrap();
        original.controller.free_state(s).unwrap();
        b
    };
    let first: Vec<[f64; 4]> = (0..400).map(|_| original.step()).collect();
    let end = fitness(&mut original);
    let mut fresh = Loop::whole_muscle(1, 0.1);
    fresh.restore(&plant_bytes, &controller_bytes, 210);
    assert_eq!(fitness(&mut fresh), tired);
    let again: Vec<[f64; 4]> = (0..400).map(|_| fresh.step()).collect();
    assert_same(&first, &again, "deserialized");
    assert_eq!(fitness(&mut fresh), end);
    // the rest: no stimulation for its remaining 11 points, then trial 2
    assert!(first[..11].iter().all(|p| p[2] == 0.0 && p[1] == 0.0));
    assert!(first[11..30].iter().any(|p| p[2] > 0.0));
}

#[test]
fn instances_are_independent() {
    let mut alone_a = Loop::new(1, 0.1);
    let a: Vec<[f64; 4]> = (0..402).map(|_| alone_a.step()).collect();
    let mut alone_b = Loop::new(1, 0.9);
    let b: Vec<[f64; 4]> = (0..402).map(|_| alone_b.step()).collect();
    let mut x = Loop::new(1, 0.1);
    let mut y = Loop::new(1, 0.9);
    let mut xa = vec![];
    let mut yb = vec![];
    for _ in 0..402 {
        xa.push(x.step());
        yb.push(y.step());
    }
    assert_same(&a, &xa, "a");
    assert_same(&b, &yb, "b");
    assert_ne!(a, b);
}

#[test]
fn the_velocity_stop_holds_the_stimulation_at_zero_through_a_saved_state_until_reset() {
    let (mut c, messages) = instantiate("FesController", "c");
    c.setup_experiment(0.0, None).unwrap();
    c.enter_initialization_mode().unwrap();
    c.set_real(&[vr::VELOCITY_STOP_LIMIT], &[0.1]).unwrap();
    c.exit_initialization_mode().unwrap();
    let stimulation = |c: &mut FmuInstance| {
        let mut v = [f64::NAN];
        c.get_real(&[vr::STIMULATION], &mut v).unwrap();
        v[0]
    };
    let stopped = |c: &mut FmuInstance| {
        let mut b = [-1];
        c.get_boolean(&[vr::VELOCITY_STOPPED], &mut b).unwrap();
        b[0] != 0
    };
    // the arm behind the reference, slower than the limit: the PD stimulates
    let mut t = 0.0;
    for _ in 0..10 {
        c.set_real(
            &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
            &[0.0, 0.05],
        )
        .unwrap();
        c.do_step(t, 0.05).unwrap();
        t += 0.05;
    }
    c.set_real(
        &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
        &[0.0, 0.05],
    )
    .unwrap();
    assert!(stimulation(&mut c) > 0.0);
    assert!(!stopped(&mut c));
    // over the limit: no stimulation from this very point on, and the flag
    c.set_real(
        &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
        &[0.0, -0.2],
    )
    .unwrap();
    assert_eq!(stimulation(&mut c), 0.0);
    assert!(stopped(&mut c));
    c.do_step(t, 0.05).unwrap();
    t += 0.05;
    assert!(
        messages_text(&messages).contains("exceeded velocityStopLimit 0.1 m/s"),
        "{}",
        messages_text(&messages)
    );
    // slow again: still stopped, for the rest of the run, and in a saved state
    c.set_real(
        &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
        &[0.0, 0.0],
    )
    .unwrap();
    assert_eq!(stimulation(&mut c), 0.0);
    let saved = c.get_state().unwrap();
    c.reset().unwrap();
    c.setup_experiment(0.0, None).unwrap();
    c.enter_initialization_mode().unwrap();
    c.set_real(&[vr::VELOCITY_STOP_LIMIT], &[0.1]).unwrap();
    c.exit_initialization_mode().unwrap();
    c.set_real(
        &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
        &[0.0, 0.05],
    )
    .unwrap();
    c.do_step(0.0, 0.05).unwrap();
    c.set_real(
        &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
        &[0.0, 0.05],
    )
    .unwrap();
    assert!(!stopped(&mut c), "fmi2Reset clears the stop");
    assert!(stimulation(&mut c) > 0.0);
    c.set_state(&saved).unwrap();
    assert!(stopped(&mut c), "the saved state holds the stop");
    c.set_real(
        &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
        &[0.0, 0.0],
    )
    .unwrap();
    assert_eq!(stimulation(&mut c), 0.0);
    c.do_step(t, 0.05).unwrap();
}

#[test]
fn reset_returns_to_instantiated() {
    let mut l = Loop::new(1, 0.1);
    let first: Vec<[f64; 4]> = (0..250).map(|_| l.step()).collect();
    for i in [&mut l.plant, &mut l.controller] {
        i.reset().unwrap();
        i.setup_experiment(0.0, None).unwrap();
        i.enter_initialization_mode().unwrap();
    }
    l.controller.set_integer(&[vr::MODE], &[1]).unwrap();
    for i in [&mut l.plant, &mut l.controller] {
        i.exit_initialization_mode().unwrap();
    }
    l.index = 0;
    let second: Vec<[f64; 4]> = (0..250).map(|_| l.step()).collect();
    assert_same(&first, &second, "after reset");
}

#[test]
fn instances_in_parallel_threads_are_independent() {
    let sequential: Vec<Vec<[f64; 4]>> = [0.1, 0.3, 0.5, 0.9]
        .iter()
        .map(|l| {
            let mut lp = Loop::new(1, *l);
            (0..603).map(|_| lp.step()).collect()
        })
        .collect();
    let parallel: Vec<Vec<[f64; 4]>> = std::thread::scope(|s| {
        let handles: Vec<_> = [0.1, 0.3, 0.5, 0.9]
            .iter()
            .map(|l| {
                s.spawn(move || {
                    let mut lp = Loop::new(1, *l);
                    (0..603).map(|_| lp.step()).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (a, b) in sequential.iter().zip(&parallel) {
        assert_same(a, b, "parallel");
    }
}

#[test]
fn plant_dynamics_beyond_the_declared_ranges_are_refused_and_steps_return() {
    // K_B2 = 1e40 used to make fmi2DoStep square a matrix forever: now the setter
    // refuses it, and within the ranges every discretisation is bounded work
    let (mut p, messages) = instantiate("FesPlant", "p");
    assert!(p.set_real(&[vr::PLANT_K_B2], &[1e40]).is_err());
    assert!(
        messages_text(&messages).contains("fmi2SetReal: K_B2 = 1e40 is above its maximum 1000")
    );
    let (mut p, _) = instantiate("FesPlant", "p");
    p.set_real(&[vr::PLANT_K_B2, vr::PLANT_WN], &[1000.0, 1000.0])
        .unwrap();
    p.enter_initialization_mode().unwrap();
    p.exit_initialization_mode().unwrap();
    p.set_real(&[vr::PLANT_STIMULATION], &[1.0]).unwrap();
    for n in 0..10 {
        p.do_step(n as f64 * 0.05, 0.05).unwrap();
    }
    let mut v = [f64::NAN; 2];
    p.get_real(&[vr::PLANT_POSITION, vr::PLANT_VELOCITY], &mut v)
        .unwrap();
    assert!(v.iter().all(|x| x.is_finite()), "{v:?}");
}

#[test]
fn a_non_finite_output_is_an_error_never_ok() {
    // a position input of -1e308 makes the PD output overflow: reading it is an error
    // naming the variable, and the stimulation stays finite and bounded
    let (mut c, messages) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    c.do_step(0.0, 0.05).unwrap();
    c.set_real(&[vr::CONTROLLER_POSITION], &[-1e308]).unwrap();
    let mut v = [0.0];
    let e = c.get_real(&[vr::PD_OUTPUT], &mut v).unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(
        messages_text(&messages).contains("fmi2GetReal: pdOutput is inf, not a finite number"),
        "{}",
        messages_text(&messages)
    );
    c.get_real(&[vr::STIMULATION], &mut v).unwrap();
    assert!(v[0].is_finite() && v[0].abs() <= 5.0, "{}", v[0]);
    // in a batch (read from the model's fields in one pass), the same error names it
    let (mut c, messages) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    c.do_step(0.0, 0.05).unwrap();
    c.set_real(&[vr::CONTROLLER_POSITION], &[-1e308]).unwrap();
    let mut batch = [0.0; 3];
    let e = c
        .get_real(
            &[vr::STIMULATION, vr::PD_OUTPUT, vr::STIMULATION],
            &mut batch,
        )
        .unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(
        messages_text(&messages).contains("fmi2GetReal: pdOutput is inf, not a finite number"),
        "{}",
        messages_text(&messages)
    );
}

/// A batch of outputs that are model fields, one that mixes them with calculated ones,
/// and the same variables one by one all read the same values.
#[test]
fn batches_of_fields_and_of_calculated_outputs_read_the_same_values() {
    let (mut p, _) = instantiate("FesPlant", "p");
    p.enter_initialization_mode().unwrap();
    p.exit_initialization_mode().unwrap();
    p.set_real(&[vr::PLANT_STIMULATION], &[0.5]).unwrap();
    for n in 0..20 {
        p.do_step(n as f64 * 0.05, 0.05).unwrap();
    }
    let refs = [
        vr::PLANT_POSITION,
        vr::PLANT_VELOCITY,
        3,
        vr::PLANT_POSITION,
    ];
    let mut one_by_one = [0.0; 4];
    for (r, v) in refs.iter().zip(one_by_one.iter_mut()) {
        let mut x = [f64::NAN];
        p.get_real(&[*r], &mut x).unwrap();
        *v = x[0];
    }
    let mut fields = [f64::NAN; 2];
    p.get_real(&[vr::PLANT_POSITION, vr::PLANT_VELOCITY], &mut fields)
        .unwrap();
    assert_eq!(fields, [one_by_one[0], one_by_one[1]]);
    let mut mixed = [f64::NAN; 4];
    p.get_real(&refs, &mut mixed).unwrap();
    assert_eq!(mixed, one_by_one);
    assert!(
        one_by_one[0] != 0.0 && one_by_one[2] != 0.0,
        "{one_by_one:?}"
    );
    // an unknown value reference after fields is refused by name
    let e = p
        .get_real(&[vr::PLANT_POSITION, 9999], &mut [0.0; 2])
        .unwrap_err();
    assert_eq!(e.status, Status::Error);
}

#[test]
fn outputs_in_initialization_mode_follow_the_parameters_just_set() {
    let (mut c, _) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.set_real(&[vr::START_Y], &[0.25]).unwrap();
    let mut y = [0.0];
    c.get_real(&[REFERENCE_Y], &mut y).unwrap();
    assert_eq!(y[0], 0.25);
}

const REFERENCE_Y: u32 = 21;

#[test]
fn serialized_states_of_another_format_are_refused_by_name() {
    let (mut c, messages) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    let state = c.get_state().unwrap();
    let bytes = c.serialize_state(&state).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    assert!(
        text.contains("\"format_version\":1"),
        "{}",
        &text[..80.min(text.len())]
    );
    let other = text.replacen("\"format_version\":1", "\"format_version\":7", 1);
    assert!(c.deserialize_state(other.as_bytes()).is_err());
    assert!(
        messages_text(&messages)
            .contains("the serialized state has format version 7, this FMU reads version 1")
    );
}

#[test]
fn string_status_is_its_own_function() {
    let (mut c, messages) = instantiate("FesController", "c");
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    let (binding, component) = unsafe { c.raw() };
    let f = binding.fmi2GetStringStatus.as_ref().unwrap();
    let mut text: *const std::ffi::c_char = std::ptr::null();
    // fmi2PendingStatus = 1: no asynchronous step ever runs, so fmi2Discard (2)
    assert_eq!(unsafe { f(component, 1, &mut text) }, 2);
    assert!(!text.is_null());
    assert_eq!(
        unsafe { std::ffi::CStr::from_ptr(text) }.to_str().unwrap(),
        ""
    );
    assert!(messages_text(&messages).is_empty());
}
