// An adaptive spec with one mistake, used through its adaptive law: the mistake alone is
// reported, not an error at every use of the adaptive traits.
#[backstep::plant(x1 = a * x1 + q * x2, x2 = u, input = u, unknown = [a])]
pub struct Model {
    pub a: f64,
}

fn main() {
    use backstep::prelude::*;
    let plant = Model { a: 1.0 };
    let x = SVector::<f64, 2>::zeros();
    let actuator = ActuatorParams { u_min: -1.0, u_max: 1.0, p1: 1.0, p2: 0.1 };
    let _ = plant.adaptive_tracking(LawInputs { x: &x, u: 0.0, reference: &[0.0; 4], gains: &[1.0; 3], actuator: &actuator }, EstimateInputs { theta_hat: &[1.0], adaptation: &[0.5] });
    let _ = plant.unknown_names();
}
