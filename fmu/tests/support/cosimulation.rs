//! A closed loop of two co-simulation FMUs stepped through the `fmi` crate, the second
//! importer beside FMPy: the controller reads the plant's outputs of the same names, the
//! plant reads the controller's command (u_c, or the filter's u), both step by Ts.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation as _, Common as _, InstanceCS as Fmi2Instance};
use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::instance::InstanceCS as Fmi3Instance;
use fmi::fmi3::{CoSimulation as _, Fmi3Model as _, GetSet as _};
use fmi::traits::{FmiImport as _, FmiInstance};
use std::collections::BTreeMap;
use std::path::Path;

/// A variable's value reference and whether it is an input, an output or neither.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Input,
    Output,
    Other,
}

/// One instance, of either version: set, get and step.
pub enum Slave {
    Two(Box<Fmi2Instance>),
    Three(Box<Fmi3Instance>),
}

impl Slave {
    pub fn set(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        match self {
            Slave::Two(s) => s
                .set_real(vrs, values)
                .map(drop)
                .map_err(|e| format!("{e:?}")),
            Slave::Three(s) => s
                .set_float64(vrs, values)
                .map(drop)
                .map_err(|e| format!("{e:?}")),
        }
    }

    pub fn get(&mut self, vrs: &[u32]) -> Result<Vec<f64>, String> {
        let mut values = vec![0.0; vrs.len()];
        match self {
            Slave::Two(s) => s
                .get_real(vrs, &mut values)
                .map(drop)
                .map_err(|e| format!("{e:?}"))?,
            Slave::Three(s) => s
                .get_float64(vrs, &mut values)
                .map(drop)
                .map_err(|e| format!("{e:?}"))?,
        }
        Ok(values)
    }

    pub fn step(&mut self, t: f64, h: f64) -> Result<(), String> {
        match self {
            Slave::Two(s) => s
                .do_step(t, h, true)
                .map(drop)
                .map_err(|e| format!("{e:?}")),
            Slave::Three(s) => {
                let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
                s.do_step(
                    t,
                    h,
                    true,
                    &mut event,
                    &mut terminate,
                    &mut early,
                    &mut last,
                )
                .map(drop)
                .map_err(|e| format!("{e:?}"))
            }
        }
    }

    /// Instantiated, initialized at t = 0 with `parameters` set first, and in step mode.
    fn start(&mut self, parameters: &[(u32, f64)]) -> Result<(), String> {
        let (vrs, values): (Vec<u32>, Vec<f64>) = parameters.iter().copied().unzip();
        match self {
            Slave::Two(s) => {
                FmiInstance::enter_initialization_mode(s.as_mut(), None, 0.0, None)
                    .map_err(|e| format!("{e:?}"))?;
                s.set_real(&vrs, &values).map_err(|e| format!("{e:?}"))?;
                FmiInstance::exit_initialization_mode(s.as_mut()).map_err(|e| format!("{e:?}"))?;
            }
            Slave::Three(s) => {
                FmiInstance::enter_initialization_mode(s.as_mut(), None, 0.0, None)
                    .map_err(|e| format!("{e:?}"))?;
                s.set_float64(&vrs, &values).map_err(|e| format!("{e:?}"))?;
                FmiInstance::exit_initialization_mode(s.as_mut()).map_err(|e| format!("{e:?}"))?;
            }
        }
        Ok(())
    }
}

/// An imported FMU: its version's import, its variables by name, its default step.
pub enum Import {
    Two(Fmi2Import),
    Three(Fmi3Import),
}

impl Import {
    pub fn open(path: &Path) -> Result<Import, String> {
        let description = fmi::import::peek_descr_path(path).map_err(|e| e.to_string())?;
        let major = fmi::schema::traits::FmiModelDescription::major_version(&description)
            .map_err(|e| e.to_string())?;
        match major {
            fmi::schema::MajorVersion::FMI2 => fmi::import::from_path(path)
                .map(Import::Two)
                .map_err(|e| e.to_string()),
            fmi::schema::MajorVersion::FMI3 => fmi::import::from_path(path)
                .map(Import::Three)
                .map_err(|e| e.to_string()),
            other => Err(format!("not an FMI 2 or 3 FMU: {other:?}")),
        }
    }

    /// Every variable's value reference and role, by name.
    pub fn variables(&self) -> BTreeMap<String, (u32, Role)> {
        match self {
            Import::Two(import) => (import.model_description().get_model_variables())
                .map(|v| {
                    let role = match v.causality {
                        fmi::schema::fmi2::Causality::Input => Role::Input,
                        fmi::schema::fmi2::Causality::Output => Role::Output,
                        _ => Role::Other,
                    };
                    (v.name.clone(), (v.value_reference, role))
                })
                .collect(),
            Import::Three(import) => (import.model_description().model_variables.iter_abstract())
                .map(|v| {
                    let role = match v.causality() {
                        fmi::schema::fmi3::Causality::Input => Role::Input,
                        fmi::schema::fmi3::Causality::Output => Role::Output,
                        _ => Role::Other,
                    };
                    (v.name().to_owned(), (v.value_reference(), role))
                })
                .collect(),
        }
    }

    /// The default experiment's step: the controller's sample period.
    pub fn step_size(&self) -> Option<f64> {
        match self {
            Import::Two(import) => import
                .model_description()
                .default_experiment
                .as_ref()
                .and_then(|e| e.step_size),
            Import::Three(import) => import
                .model_description()
                .default_experiment
                .as_ref()
                .and_then(|e| e.step_size),
        }
    }

    pub fn instantiate(&self, name: &str) -> Result<Slave, String> {
        match self {
            Import::Two(import) => import
                .instantiate_cs(name, false, true)
                .map(|s| Slave::Two(Box::new(s)))
                .map_err(|e| e.to_string()),
            Import::Three(import) => import
                .instantiate_cs(name, false, true, false, false, &[])
                .map(|s| Slave::Three(Box::new(s)))
                .map_err(|e| e.to_string()),
        }
    }
}

/// A closed-loop run: per sample t, the plant's states, u and the applied u_c.
pub struct Loop {
    pub rows: Vec<Vec<f64>>,
}

/// The two FMUs stepped `steps` times at the controller's period from the plant's start.
pub fn run(controller: &Path, plant: &Path, steps: usize) -> Result<Loop, String> {
    let (c_import, p_import) = (Import::open(controller)?, Import::open(plant)?);
    let (cv, pv) = (c_import.variables(), p_import.variables());
    let ts = c_import
        .step_size()
        .ok_or("the controller has no default step size")?;
    let (mut c, mut p) = (
        c_import.instantiate("controller")?,
        p_import.instantiate("plant")?,
    );
    c.start(&[])?;
    p.start(&[])?;
    // The plant's outputs the controller reads (the states, and u when measured).
    let wired: Vec<&String> = (pv.iter())
        .filter(|(name, (_, role))| {
            *role == Role::Output && cv.get(*name).is_some_and(|v| v.1 == Role::Input)
        })
        .map(|(name, _)| name)
        .collect();
    let ordered = order_states(&wired, &pv);
    let plant_outputs: Vec<u32> = ordered.iter().map(|n| pv[*n].0).collect();
    let controller_inputs: Vec<u32> = ordered.iter().map(|n| cv[*n].0).collect();
    // What the plant reads: u_c held on its actuator, or the filter's u.
    let (command, held) = match pv.get("u_c") {
        Some(&(vr, Role::Input)) => (cv["u_c"].0, vr),
        _ => {
            let (name, &(vr, _)) = pv
                .iter()
                .find(|(_, (_, role))| *role == Role::Input)
                .ok_or("the plant has no input")?;
            (cv[name].0, vr)
        }
    };
    let filter_u = (!pv.contains_key("u_c")).then_some(command);
    let mut rows = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * ts;
        let measured = p.get(&plant_outputs)?;
        c.set(&controller_inputs, &measured)?;
        let u_c = c.get(&[cv["u_c"].0])?[0];
        let applied = if filter_u.is_some() {
            c.get(&[command])?[0]
        } else {
            u_c
        };
        p.set(&[held], &[applied])?;
        let mut row = vec![t];
        row.extend(&measured);
        if let Some(u) = filter_u {
            row.extend(c.get(&[u])?);
        }
        row.push(u_c);
        rows.push(row);
        c.step(t, ts)
            .map_err(|e| format!("the controller's step at t = {t}: {e}"))?;
        p.step(t, ts)
            .map_err(|e| format!("the plant's step at t = {t}: {e}"))?;
    }
    Ok(Loop { rows })
}

/// The wired names in value-reference order: the plant's states first, then u.
fn order_states<'n>(wired: &[&'n String], pv: &BTreeMap<String, (u32, Role)>) -> Vec<&'n String> {
    let mut ordered = wired.to_vec();
    ordered.sort_by_key(|name| pv[*name].0);
    ordered
}
