//! The block laws' operations against the number of inputs m (docs/performance.md): u_c of
//! both laws, at n = 2, on a family whose G_1 is dense and state-dependent and G_2 dense, for
//! m = 1, 2, 3, 4, 6, and on the shipped block specs
//! (`cargo run --release -p backstep-bench --example block_growth` writes them).

use backstep_design::{Design, Function, LawKind, design_from_toml};
use std::path::Path;

/// The widths measured.
pub const WIDTHS: [usize; 5] = [1, 2, 3, 4, 6];

/// One row: a plant, its width, and the operations of each law's u_c (the command-only
/// function, every input's u_c_j).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BlockRow {
    pub plant: String,
    pub inputs: usize,
    pub tracking: usize,
    pub constrained: usize,
}

/// The family's spec of width m: x_j' = -x_j/2 + w_j + 0.2 sum_{k != j} cos(x_k) w_k and
/// w_j' = 0.1 x_j w_j + u_j + 0.1 sum_{k != j} u_k (with m = 1 the coupling sums are empty;
/// a 1 x 1 mass matrix of 1 keeps it on the block path).
pub fn family_spec(m: usize) -> String {
    let names = |prefix: &str| {
        (1..=m)
            .map(|j| format!("\"{prefix}{j}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut dynamics = String::new();
    for j in 1..=m {
        let coupling: String = (1..=m)
            .filter(|&k| k != j)
            .map(|k| format!(" + 0.2 * x{k}.cos() * w{k}"))
            .collect();
        dynamics.push_str(&format!("x{j} = \"-0.5 * x{j} + w{j}{coupling}\"\n"));
    }
    for j in 1..=m {
        let coupling: String = (1..=m)
            .filter(|&k| k != j)
            .map(|k| format!(" + 0.1 * u{k}"))
            .collect();
        dynamics.push_str(&format!("w{j} = \"0.1 * x{j} * w{j} + u{j}{coupling}\"\n"));
    }
    let mass = if m == 1 {
        "\n[mass]\nlevel = 2\nmatrix = [[\"1.0\"]]\n"
    } else {
        ""
    };
    format!(
        "name = \"Dense{m}\"\nstates = [[{}], [{}]]\ninput = [{}]\n\n[dynamics]\n{dynamics}{mass}",
        names("x"),
        names("w"),
        names("u")
    )
}

/// A row for a design.
fn row(plant: &str, design: &Design) -> BlockRow {
    let operations = |law| {
        Function::Command(law)
            .schedule(design)
            .body
            .total_operations()
    };
    BlockRow {
        plant: plant.to_owned(),
        inputs: design.shape().inputs(),
        tracking: operations(LawKind::Tracking),
        constrained: operations(LawKind::Constrained),
    }
}

/// Every row: the family by width, then the shipped block specs.
pub fn measure() -> Result<Vec<BlockRow>, String> {
    let mut rows = Vec::new();
    for m in WIDTHS {
        let design =
            design_from_toml(&family_spec(m), &format!("dense{m}")).map_err(|e| e.to_string())?;
        rows.push(row(&format!("dense{m}"), &design));
    }
    let specs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/block");
    for stem in ["arm2", "ship3", "coupled2"] {
        let path = specs.join(format!("{stem}.toml"));
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let design = design_from_toml(&text, stem).map_err(|e| e.to_string())?;
        rows.push(row(stem, &design));
    }
    Ok(rows)
}

/// The rows as CSV, with a header.
pub fn to_csv(rows: &[BlockRow]) -> String {
    let mut csv = "plant,inputs,tracking_uc_operations,constrained_uc_operations\n".to_owned();
    for r in rows {
        csv.push_str(&format!(
            "{},{},{},{}\n",
            r.plant, r.inputs, r.tracking, r.constrained
        ));
    }
    csv
}
