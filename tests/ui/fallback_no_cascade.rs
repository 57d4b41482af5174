// A spec with one mistake, used as a plant: the user sees that mistake alone, not an error
// at every use of the plant's traits.
#[backstep::plant(x1 = q * x1 + x2, x2 = u, input = u)]
pub struct Model {}

fn main() {
    use backstep::prelude::*;
    let plant = Model {};
    let x = SVector::<f64, 2>::zeros();
    let _ = plant.vector_field(&x, 0.0);
    let actuator = ActuatorParams { u_min: -1.0, u_max: 1.0, p1: 1.0, p2: 0.1 };
    let _ = plant.tracking(LawInputs { x: &x, u: 0.0, reference: &[0.0; 4], gains: &[1.0; 3], actuator: &actuator });
    let _ = plant.state_names();
}
