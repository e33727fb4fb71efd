//! `skidlab paper`: the paper's four scenarios with every law, against its numbers.

use super::super::export::{check_parquet_out, emit};
use super::super::prelude::*;
use anyhow::{Context, Result};

pub(crate) fn paper(a: PaperArgs, reg: &Registry) -> Result<()> {
    let format = if a.markdown {
        FormatArg::Markdown
    } else {
        a.output.format
    };
    check_parquet_out(format, a.output.out.as_deref())?;
    let sc = scale(a.figures.dpi)?;
    if let Some(dir) = &a.figures.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating --plots directory {}", dir.display()))?;
    }
    let title = match a.robot {
        RobotArg::Default => "fr = 0.05, μ = 0.5, τmax = 150 N·m",
        RobotArg::Alternative => "fr = 0.12, μ = 0.88, τmax = 250 N·m",
    };
    let mut figures = |stem: &str,
                       title: &str,
                       cfg: &crate::sim::RunConfig,
                       m: &crate::sim::RunMetrics,
                       trace: &crate::sim::Trace|
     -> Result<(), crate::ops::OpError> {
        let Some(dir) = &a.figures.plots else {
            return Ok(());
        };
        let mut ctx = crate::analysis::plot::figures::TraceContext::of(cfg, None, m.failure_time_s);
        ctx.title = title.to_string();
        crate::analysis::plot::figures::paper_figures(dir, stem, &ctx, &trace.samples, &sc)?;
        Ok(())
    };
    let r = crate::ops::paper::paper(robot(a.robot), title, a.seed, reg, &mut figures)?;
    emit(&r, format, a.output.out.as_deref(), "paper")?;
    if let Some(dir) = &a.figures.plots {
        errln!("figures written to {}", dir.display());
    }
    Ok(())
}
