//! The controller's own nominal model of the plant, for the `predicted` feedthrough:
//! a one-step prediction of the position at the next communication point.
//!
//! The position and velocity are measured; the muscle's two states (T_beta and its
//! rate) are not, so the model runs them open loop from the stimulation the controller
//! itself emitted. With the nominal parameters (the plant's defaults) the model is the
//! plant's own discretisation ([`DiscretePlant`]) and the prediction is the plant's next
//! position to the last bit; with a mismatched patient it is a model error of one step.

use fes_plant::arm_robot::ArmRobotParameters;
use fes_plant::muscle::MuscleParameters;
use fes_plant::plant::DiscretePlant;
use serde::{Deserialize, Serialize};

/// The plant parameters the controller assumes (FMI names `plantModel.*`).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct PlantModel {
    pub arm_robot: ArmRobotParameters,
    pub muscle: MuscleParameters,
}

impl PlantModel {
    /// Check every parameter; the message names it as `plantModel.<name>`.
    pub fn validate(&self) -> Result<(), String> {
        self.arm_robot.validate_as("plantModel.")?;
        self.muscle.validate_as("plantModel.")
    }
}

/// One-step position predictor over the controller's communication step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PositionPredictor {
    discrete: DiscretePlant,
    /// estimated [T_beta, dT_beta/dt] at the current communication point
    muscle: [f64; 2],
}

impl PositionPredictor {
    pub fn new(model: &PlantModel, step: f64) -> Result<Self, String> {
        model.validate()?;
        let discrete = DiscretePlant::new(&model.arm_robot, &model.muscle, step)
            .map_err(|e| format!("the controller's plant model (plantModel.*): {e}"))?;
        Ok(PositionPredictor {
            discrete,
            muscle: [0.0; 2],
        })
    }

    /// From the measured position and velocity at this point and the stimulation held
    /// over the step, the position at the next point; the muscle estimate moves on.
    pub fn predict(&mut self, position: f64, velocity: f64, stimulation: f64) -> f64 {
        let x = [self.muscle[0], self.muscle[1], position, velocity];
        let next = self.discrete.next(&x, stimulation);
        self.muscle = [next[0], next[1]];
        next[2]
    }

    /// The plant is back at rest (the reset step).
    pub fn clear(&mut self) {
        self.muscle = [0.0; 2];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fes_plant::FesPlant;

    #[test]
    fn nominal_prediction_is_the_plants_next_position_exactly() {
        let mut plant = FesPlant::default();
        let mut predictor = PositionPredictor::new(&PlantModel::default(), 0.05).unwrap();
        for n in 0..300 {
            let w = (n as f64 * 0.07).sin() * 2.0;
            let predicted = predictor.predict(plant.position(), plant.velocity(), w);
            plant.stimulation = w;
            plant.advance(0.05).unwrap();
            assert_eq!(predicted, plant.position(), "step {n}");
        }
    }

    #[test]
    fn mismatch_gives_a_one_step_error_only() {
        // the patient has 30 % more damping than the model: the prediction error stays
        // small because position and velocity are re-measured at every step
        let mut plant = FesPlant::default();
        plant.arm_robot.virtual_damping *= 1.3;
        let mut predictor = PositionPredictor::new(&PlantModel::default(), 0.05).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let predicted = predictor.predict(plant.position(), plant.velocity(), 1.0);
            plant.stimulation = 1.0;
            plant.advance(0.05).unwrap();
            worst = worst.max((predicted - plant.position()).abs());
        }
        assert!(worst > 0.0 && worst < 1e-3, "worst one-step error {worst}");
    }

    #[test]
    fn invalid_model_parameter_is_named() {
        let mut model = PlantModel::default();
        model.muscle.natural_frequency = -1.0;
        let e = PositionPredictor::new(&model, 0.05).unwrap_err();
        assert!(e.contains("plantModel.wn"), "{e}");
    }
}
