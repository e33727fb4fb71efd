//! `skidlab report`: one self-contained HTML file of a sweep (see [`crate::ops::report`]).

use super::super::prelude::*;
use crate::ops::{report as op, view};

pub(crate) fn report(mut a: ReportArgs, reg: &Registry) -> Result<()> {
    view::check_threshold(a.view.threshold)?;
    a.dirs = super::search::dedupe_searches(&a.dirs, a.view.dedupe)?;
    if super::search::report(&a, reg)? {
        return Ok(());
    }
    let mut set = open_set(&a.dirs, a.view.dedupe)?;
    let r = view::resolve(&a.view.view(), &set, reg)?;
    let c = verified(&mut set)?;
    let opts = op::ReportOptions {
        generated: (!a.no_timestamp)
            .then(|| chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)),
        dirs: a.dirs.clone(),
    };
    let html = op::report(&set, &c, &r, reg, &opts)?;
    write_out(&a.out, html.as_bytes(), "--out")?;
    if a.out.as_os_str() != "-" {
        errln!("report written to {}", a.out.display());
    }
    Ok(())
}
