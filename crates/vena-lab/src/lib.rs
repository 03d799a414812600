//! Studies on the simulated rig: closed-loop [`cohort`]s of trials over sampled subjects, the
//! open-loop [`evaluation`] of the entry detectors against the ground truth, and the fit of a
//! profile to the paper's [`in_vivo`] campaign.

pub mod benchmark;
pub mod cohort;
pub mod confirmation;
pub mod evaluation;
pub mod gated_cohort;
pub mod in_vivo;
pub mod labelled;
pub mod simulated_set;
pub mod trace_fit;

pub use cohort::{
    Attempt, CohortConfig, CohortError, CohortReport, MeanSd, RunAttempt, SubjectRecord,
    run_cohort, run_cohort_with,
};
pub use evaluation::{
    Cohort, DelayStats, DetectorReport, DetectorTrial, Evaluation, EvaluationConfig,
    EvaluationError, Trial, TrialInsertion, Verdict, VerdictCounts, evaluate,
    evaluate_with_progress, trial_insertion,
};
