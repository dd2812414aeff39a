//! The FMI 3.0 API of the packaged shared libraries (target/fmu/fmi3): its state
//! machine, bad arguments, foreign instances, arrays, the FMU state, and the same
//! series as the FMI 2.0 API of the same binary.

use fmi_boundary::import::Status;
use fmi_boundary::import3::Fmu3Instance;
use integration_tests::*;

fn text(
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

const SAMPLES_PER_TRIAL: u32 = 30;
const TRIAL_LEARNED_OFFSET: u32 = 31;
const TRIAL_CONSTRAINT: u32 = 32;
const INITIAL_LEARNED_OFFSET: u32 = 130;
const TIME: u32 = 999_999;

fn initialised(
    name: &str,
) -> (
    Fmu3Instance,
    std::sync::Arc<std::sync::Mutex<Vec<fmi_boundary::import::LogMessage>>>,
) {
    let (mut c, messages) = instantiate3(name, "c");
    c.setup_experiment(0.0, None);
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    (c, messages)
}

#[test]
fn the_state_machine_refuses_out_of_order_calls_and_reset_recovers() {
    let (mut c, messages) = instantiate3("FesController", "c");
    let e = c.do_step(0.0, 0.05).unwrap_err();
    assert_eq!(e.status, Status::Error);
    assert!(
        text(&messages).contains("fmi3DoStep may not be called in state Instantiated"),
        "{}",
        text(&messages)
    );
    // the error state: only getters, fmi3SetFMUState, fmi3Reset and fmi3FreeInstance
    assert!(c.enter_initialization_mode().is_err());
    let mut v = [f64::NAN];
    c.get_float64(&[vr::STIMULATION], &mut v).unwrap();
    assert_eq!(v[0], 0.0, "the stimulation is held at 0 in the error state");
    c.reset().unwrap();
    c.enter_initialization_mode().unwrap();
    c.exit_initialization_mode().unwrap();
    let report = c.do_step(0.0, 0.05).unwrap();
    assert!(
        !report.discarded
            && !report.terminate_simulation
            && !report.early_return
            && !report.event_handling_needed
    );
    assert_eq!(report.last_successful_time, 0.05);
    // time, the independent variable, is the communication point
    let mut t = [0.0];
    c.get_float64(&[TIME], &mut t).unwrap();
    assert_eq!(t[0], 0.05);
    assert!(c.set_float64(&[TIME], &[1.0]).is_err());
    assert!(
        text(&messages).contains("time (value reference 999999) cannot be set"),
        "{}",
        text(&messages)
    );
}

#[test]
fn types_counts_and_ranges_are_checked() {
    let (mut c, messages) = initialised("FesController");
    // a Float64 variable read as Int32, an unknown value reference, a wrong count
    let mut i = [0i32];
    assert!(c.get_int32(&[vr::STIMULATION], &mut i).is_err());
    assert!(
        text(&messages)
            .contains("value reference 10 is a Float64 variable (stimulation), not Int32"),
        "{}",
        text(&messages)
    );
    c.reset().unwrap();
    c.enter_initialization_mode().unwrap();
    let mut two = [0.0; 2];
    assert!(c.get_float64(&[vr::STIMULATION], &mut two).is_err());
    assert!(
        text(&messages).contains("hold 1 values but nValues is 2"),
        "{}",
        text(&messages)
    );
    c.reset().unwrap();
    assert!(c.set_float64(&[vr::MAX_STIMULATION], &[-1.0]).is_err());
    assert!(
        text(&messages).contains("maxStimulation = -1 is refused"),
        "{}",
        text(&messages)
    );
    c.reset().unwrap();
    assert!(
        c.set_float64(&[vr::CONTROLLER_POSITION], &[f64::NAN])
            .is_err()
    );
    // types the model has none of: fmi3OK for none, an error naming the first otherwise
    c.reset().unwrap();
    c.enter_initialization_mode().unwrap();
    let mut none: [i64; 0] = [];
    c.get_int64(&[], &mut none).unwrap();
    let mut one = [0i64];
    assert!(c.get_int64(&[vr::TRIAL], &mut one).is_err());
    assert!(
        text(&messages).contains("value reference 16 is a Int32 variable (trial), not Int64"),
        "{}",
        text(&messages)
    );
}

#[test]
fn arrays_are_read_and_set_whole_sized_by_the_structural_parameter() {
    let (mut c, _) = instantiate3("FesController", "c");
    c.enter_initialization_mode().unwrap();
    let mut n = [0u64];
    c.get_uint64(&[SAMPLES_PER_TRIAL], &mut n).unwrap();
    assert_eq!(n[0], 201);
    // a NaN in an array bounded on one side: the bound it has, not "in [0, inf]"
    let (mut bad, messages) = instantiate3("FesController", "bad");
    bad.enter_initialization_mode().unwrap();
    let mut nan = vec![0.0; 201];
    nan[7] = f64::NAN;
    assert!(bad.set_float64(&[131], &nan).is_err());
    assert!(
        text(&messages)
            .contains("initialConstraintProfile = NaN is refused: expected a finite value >= 0"),
        "{}",
        text(&messages)
    );
    let offset: Vec<f64> = (0..201).map(|k| 1e-4 * k as f64).collect();
    c.set_float64(&[INITIAL_LEARNED_OFFSET], &offset).unwrap();
    c.exit_initialization_mode().unwrap();
    // two arrays and a scalar in one call: 201 + 201 + 1 values
    let mut values = vec![0.0; 403];
    c.get_float64(
        &[TRIAL_LEARNED_OFFSET, TRIAL_CONSTRAINT, vr::LEARNED_OFFSET],
        &mut values,
    )
    .unwrap();
    assert_eq!(&values[..201], offset.as_slice());
    assert!(
        values[201..402].iter().all(|v| *v == 0.0),
        "no constraint before trial 0 ends"
    );
    assert_eq!(values[402], offset[0]);
    // after one trial (201 points) the learned offset moved from the initial one
    for k in 0..201 {
        c.set_float64(&[vr::CONTROLLER_POSITION], &[0.0]).unwrap();
        c.do_step(k as f64 * 0.05, 0.05).unwrap();
    }
    let mut after = vec![0.0; 201];
    c.get_float64(&[TRIAL_LEARNED_OFFSET], &mut after).unwrap();
    assert_ne!(after, offset);
    let mut constraint = vec![0.0; 201];
    c.get_float64(&[TRIAL_CONSTRAINT], &mut constraint).unwrap();
    assert!(
        constraint.iter().all(|v| *v > 0.0 && *v == constraint[0]),
        "the peak rule's level at every sample"
    );
}

#[test]
fn the_fmu_state_round_trips_and_an_fmi2_state_is_refused() {
    let (mut c, messages) = initialised("FesController");
    for k in 0..250 {
        c.set_float64(&[vr::CONTROLLER_POSITION], &[0.001 * k as f64])
            .unwrap();
        c.do_step(k as f64 * 0.05, 0.05).unwrap();
    }
    let state = c.get_state().unwrap();
    let bytes = c.serialize_state(&state).unwrap();
    let mut expected = Vec::new();
    for k in 250..450 {
        c.set_float64(&[vr::CONTROLLER_POSITION], &[0.001 * k as f64])
            .unwrap();
        let mut s = [0.0];
        c.get_float64(&[vr::STIMULATION], &mut s).unwrap();
        expected.push(s[0]);
        c.do_step(k as f64 * 0.05, 0.05).unwrap();
    }
    let (mut other, _) = instantiate3("FesController", "other");
    let restored = other.deserialize_state(&bytes).unwrap();
    other.set_state(&restored).unwrap();
    for (j, k) in (250..450).enumerate() {
        other
            .set_float64(&[vr::CONTROLLER_POSITION], &[0.001 * k as f64])
            .unwrap();
        let mut s = [0.0];
        other.get_float64(&[vr::STIMULATION], &mut s).unwrap();
        assert_eq!(s[0], expected[j], "point {k}");
        other.do_step(k as f64 * 0.05, 0.05).unwrap();
    }
    c.free_state(state).unwrap();
    other.free_state(restored).unwrap();
    // a state the FMI 2.0 API saved belongs to another token: refused by name
    let (mut two, _) = instantiate("FesController", "two");
    two.setup_experiment(0.0, None).unwrap();
    two.enter_initialization_mode().unwrap();
    two.exit_initialization_mode().unwrap();
    let saved = two.get_state().unwrap();
    let fmi2_bytes = two.serialize_state(&saved).unwrap();
    assert!(c.deserialize_state(&fmi2_bytes).is_err());
    assert!(
        text(&messages).contains("an FMI 2.0 state cannot be restored into an FMI 3.0 instance"),
        "{}",
        text(&messages)
    );
}

#[test]
fn foreign_instances_and_null_pointers_are_refused_without_a_crash() {
    let (c3, _) = initialised("FesController");
    let (c2, _) = instantiate("FesController", "two");
    // SAFETY: the calls below pass pointers the functions must refuse, never follow
    unsafe {
        let (binding3, instance3) = c3.raw();
        let (binding2, component2) = c2.raw();
        let vr = [vr::STIMULATION];
        let mut value = [0.0f64];
        let get3 = binding3.fmi3GetFloat64.as_ref().unwrap();
        // an FMI 2.0 instance of the same library given to an fmi3 function
        assert_eq!(get3(component2, vr.as_ptr(), 1, value.as_mut_ptr(), 1), 3);
        // and the other way round
        let get2 = binding2.fmi2GetReal.as_ref().unwrap();
        assert_eq!(get2(instance3, vr.as_ptr(), 1, value.as_mut_ptr()), 3);
        // null and dangling instances
        assert_eq!(
            get3(std::ptr::null_mut(), vr.as_ptr(), 1, value.as_mut_ptr(), 1),
            3
        );
        assert_eq!(
            get3(0x1000 as *mut _, vr.as_ptr(), 1, value.as_mut_ptr(), 1),
            3
        );
        // null arrays announced to hold values
        assert_eq!(
            get3(instance3, std::ptr::null(), 1, value.as_mut_ptr(), 1),
            3
        );
        let step = binding3.fmi3DoStep.as_ref().unwrap();
        let (mut a, mut b, mut d, mut t) = (false, false, false, 0.0);
        assert_eq!(
            step(
                instance3,
                0.0,
                0.05,
                true,
                &mut a,
                &mut b,
                std::ptr::null_mut(),
                &mut t
            ),
            3
        );
        let _ = (&mut d,);
        // Model Exchange is refused: NULL, never a half-made instance
        let me = binding3.fmi3InstantiateModelExchange.as_ref().unwrap();
        let instance = me(
            c"me".as_ptr(),
            c"{token}".as_ptr(),
            c"".as_ptr(),
            false,
            false,
            std::ptr::null_mut(),
            None,
        );
        assert!(instance.is_null());
    }
}

#[test]
fn the_fmi3_api_gives_the_fmi2_series_of_the_same_binary() {
    // PD + P-ILC + constraint against a fixed first-order "plant" computed here: the
    // controller's stimulation, sample by sample, through both APIs
    let (mut c3, _) = initialised("FesController");
    let (mut c2, _) = instantiate("FesController", "two");
    c2.setup_experiment(0.0, None).unwrap();
    c2.enter_initialization_mode().unwrap();
    c2.exit_initialization_mode().unwrap();
    let (mut y3, mut y2) = (0.0f64, 0.0f64);
    for k in 0..(3 * 201) {
        let t = k as f64 * 0.05;
        c3.set_float64(
            &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
            &[y3, 0.0],
        )
        .unwrap();
        c2.set_real(
            &[vr::CONTROLLER_POSITION, vr::CONTROLLER_VELOCITY],
            &[y2, 0.0],
        )
        .unwrap();
        let (mut s3, mut s2) = ([0.0], [0.0]);
        c3.get_float64(&[vr::STIMULATION], &mut s3).unwrap();
        c2.get_real(&[vr::STIMULATION], &mut s2).unwrap();
        assert_eq!(s3[0], s2[0], "point {k}");
        y3 += 0.05 * (0.02 * s3[0] - y3);
        y2 += 0.05 * (0.02 * s2[0] - y2);
        if k % 201 == 200 {
            y3 = 0.0;
            y2 = 0.0;
        }
        c3.do_step(t, 0.05).unwrap();
        c2.do_step(t, 0.05).unwrap();
    }
}

#[test]
fn start_and_stop_times_follow_one_rule_in_both_api_versions() {
    // fmi2SetupExperiment and fmi3EnterInitializationMode under the same rule: startTime
    // finite; a defined stopTime finite and >= startTime (+inf refused: a run without an
    // end has stopTimeDefined = false)
    let cases: [(f64, Option<f64>, bool); 9] = [
        (0.0, None, true),
        (0.0, Some(10.0), true),
        (2.0, Some(2.0), true),
        (-1.0, Some(f64::MAX), true),
        (0.0, Some(f64::INFINITY), false),
        (0.0, Some(f64::NAN), false),
        (1.0, Some(0.5), false),
        (f64::NAN, None, false),
        (f64::INFINITY, Some(f64::INFINITY), false),
    ];
    for (start, stop, accepted) in cases {
        let (mut two, log2) = instantiate("FesController", "c");
        let fmi2 = two.setup_experiment(start, stop);
        let (mut three, log3) = instantiate3("FesController", "c");
        three.setup_experiment(start, stop);
        let fmi3 = three.enter_initialization_mode();
        assert_eq!(fmi2.is_ok(), accepted, "FMI 2.0, {start} to {stop:?}");
        assert_eq!(fmi3.is_ok(), accepted, "FMI 3.0, {start} to {stop:?}");
        if !accepted {
            // the same words, the function named
            let (m2, m3) = (text(&log2), text(&log3));
            let expected = if start.is_finite() {
                "expected a finite stopTime >= startTime"
            } else {
                "startTime must be finite"
            };
            assert!(
                m2.contains(&format!("fmi2SetupExperiment: {expected}")),
                "{m2}"
            );
            assert!(
                m3.contains(&format!("fmi3EnterInitializationMode: {expected}")),
                "{m3}"
            );
        }
    }
}
