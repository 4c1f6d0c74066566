//! `taskframe explain [CODE]`: a rule's long description with a wrong and a
//! right example, or the list of rules.

use super::{Usage, fail};
use crate::rules::{self, Severity};
use std::process::ExitCode;

pub(super) fn explain(code: Option<String>) -> ExitCode {
    match code {
        None => {
            for r in rules::RULES {
                let sev = match r.severity {
                    Severity::Error => "error",
                    Severity::Warning => "warning",
                };
                println!("{}  {:<24} {:<8} {}", r.code.0, r.name, sev, r.summary);
            }
            ExitCode::SUCCESS
        }
        Some(c) => match rules::lookup(&c) {
            Some(r) => {
                print!("{}", rules::explain(r));
                ExitCode::SUCCESS
            }
            None => fail(&Usage(format!(
                "no rule `{c}`; `taskframe explain` lists them"
            ))),
        },
    }
}
