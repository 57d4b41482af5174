//! Runs a controller FMU and a plant FMU in closed loop through the `fmi` crate and prints
//! the run as JSON rows `[t, x..., u, u_c]` of exact floats: the Python suite holds FMPy's
//! loop of the same FMUs to it, bit for bit.
//!
//! `cargo run -p backstep-fmu --example fmi_loop -- CONTROLLER.fmu PLANT.fmu STEPS`

#[path = "../tests/support/cosimulation.rs"]
mod cosimulation;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [controller, plant, steps] = args.as_slice() else {
        eprintln!("usage: fmi_loop CONTROLLER.fmu PLANT.fmu STEPS");
        return ExitCode::FAILURE;
    };
    let Ok(steps) = steps.parse::<usize>() else {
        eprintln!("error: STEPS = {steps} is not a count");
        return ExitCode::FAILURE;
    };
    match cosimulation::run(controller.as_ref(), plant.as_ref(), steps) {
        Ok(run) => match serde_json::to_string(&run.rows) {
            Ok(json) => {
                println!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: the run as JSON: {e}");
                ExitCode::FAILURE
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
