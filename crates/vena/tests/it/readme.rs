//! The README's tables that the program computes are the program's output: "Table 2, paper vs
//! vena" is `vena sweep --table2 --format markdown`, row for row, so it cannot drift.

use crate::support::{stderr, stdout, vena};

/// The Markdown tables (runs of lines starting with `|`) of the README's section `heading`.
fn readme_tables(heading: &str) -> Vec<Vec<String>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let section: Vec<&str> = text
        .lines()
        .skip_while(|l| *l != heading)
        .skip(1)
        .take_while(|l| !l.starts_with("## "))
        .collect();
    assert!(!section.is_empty(), "README.md has no section {heading:?}");
    let mut tables: Vec<Vec<String>> = Vec::new();
    let mut previous_was_row = false;
    for line in section {
        let row = line.starts_with('|');
        match (row, previous_was_row) {
            (true, true) => tables.last_mut().unwrap().push(line.to_string()),
            (true, false) => tables.push(vec![line.to_string()]),
            _ => {}
        }
        previous_was_row = row;
    }
    tables
}

#[test]
fn readme_table2_is_the_programs_output() {
    let tables = readme_tables("## Table 2, paper vs vena");
    let commands: [&[&str]; 2] = [
        &["sweep", "--table2", "--format", "markdown"],
        &[
            "sweep",
            "--table2",
            "--profile",
            "pork-phantom",
            "--format",
            "markdown",
        ],
    ];
    assert_eq!(tables.len(), commands.len(), "{tables:#?}");
    for (table, args) in tables.iter().zip(commands) {
        let o = vena(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let program: Vec<String> = stdout(&o).lines().map(str::to_string).collect();
        assert_eq!(
            program.len(),
            table.len(),
            "vena {}:\n{}",
            args.join(" "),
            stdout(&o)
        );
        for (readme_row, program_row) in table.iter().zip(&program) {
            assert_eq!(
                readme_row,
                program_row,
                "README.md has drifted from `vena {}`; paste its output:\n{}",
                args.join(" "),
                stdout(&o)
            );
        }
    }
}

#[test]
fn readme_cross_validation_table_is_the_programs_output() {
    let tables = readme_tables("## Calibration");
    let args = ["calibrate", "paper-ansys", "--cross-validate"];
    let o = vena(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let program: Vec<String> = stdout(&o)
        .lines()
        .filter(|l| l.starts_with('|'))
        .map(str::to_string)
        .collect();
    assert_eq!(
        tables.first(),
        Some(&program),
        "README's first table under Calibration is not `vena {}`",
        args.join(" ")
    );
}

/// The first table of "Benchmark on labelled traces" is `vena evaluate --traces` on the set
/// `--write-traces --trials 1000 --seed 2` writes, row for row.
#[test]
fn readme_benchmark_table_is_the_programs_output() {
    let tables = readme_tables("## Benchmark on labelled traces");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bench");
    let dir = dir.to_str().unwrap();
    let o = vena(&[
        "evaluate",
        "--write-traces",
        dir,
        "--trials",
        "1000",
        "--seed",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vena(&["evaluate", "--traces", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    let program: Vec<String> = stdout(&o)
        .lines()
        .filter(|l| l.starts_with('|'))
        .map(str::to_string)
        .collect();
    assert_eq!(
        tables[0],
        program,
        "vena evaluate --traces:\n{}",
        stdout(&o)
    );
}

/// The calibration's times in the prose are the optimiser table's (the default optimiser's
/// rows): the README cannot claim a time its own table contradicts.
#[test]
fn readme_calibration_times_are_the_tables() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let prose: String = text
        .lines()
        .skip_while(|l| *l != "## Calibration")
        .take_while(|l| !l.starts_with("### "))
        .collect::<Vec<_>>()
        .join(" ");
    let table = &readme_tables("## Calibration")
        .into_iter()
        .find(|t| t[0].contains("optimiser") && t[0].contains("wall"))
        .expect("the optimiser table");
    for profile in ["paper-ansys", "pork-phantom"] {
        let row: Vec<&str> = table
            .iter()
            .find(|r| r.starts_with(&format!("| {profile} | nelder-mead (default")))
            .unwrap_or_else(|| panic!("no default row for {profile}"))
            .split('|')
            .map(str::trim)
            .collect();
        let (wall, cpu) = (row[5], row[6]);
        let said = prose
            .split(&format!("`{profile}` takes "))
            .nth(1)
            .unwrap_or_else(|| panic!("the prose gives no time for {profile}"));
        let said = &said[..said.find("\n\n").unwrap_or(said.len()).min(320)];
        assert!(
            said.starts_with(&format!("{cpu} of CPU")),
            "{profile}: {said:?} vs CPU {cpu}"
        );
        assert!(said.contains(wall), "{profile}: {said:?} vs wall {wall}");
    }
}
