//! Planning until enough grasps are accepted: independent planning attempts, each from its own
//! seeded stream, run in parallel batches until `wanted` grasps are accepted, a time budget is
//! spent or an attempt cap is reached. What `grasp plan --grasps N --budget-ms B` and the
//! report's hand × object matrix run.
//!
//! Determinism: attempt `k` always draws from stream `(seed, k)` and batches have a fixed size,
//! so the attempts made are the same whatever the thread count; the budget decides only how
//! many attempts start (set `max_attempts` and an ample budget for a machine-independent result).
//! An attempt that starts within the budget runs to its end, one that would start after it is
//! not started, and the outcome is always a prefix `0..K` of the attempts: a search overruns its
//! budget by at most the attempts running when it is spent (one per thread), not by a batch.

use crate::hand::HandModel;
use crate::planner::{PlanOutcome, Planner, PlannerParams};
use crate::{FingertipHierarchy, FingertipSpace, HftsError};
use grasp_wrench::sampling::task_rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// How many grasps to look for, and for how long.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SearchParams {
    /// Accepted grasps wanted (≥ 1).
    pub wanted: usize,
    /// Wall-time budget of planning: no attempt starts after it (the first always runs), and an
    /// attempt that started within it runs to its end.
    pub budget: Duration,
    /// Attempts at most (`None`: as many as the budget allows).
    pub max_attempts: Option<usize>,
    /// Attempts per parallel batch; 0 picks `max(wanted, 4)`.
    pub batch: usize,
    /// Seed of the attempts' streams.
    pub seed: u64,
    /// Stop as soon as the attempts so far hold `wanted` accepted grasps: the outcome is then
    /// attempts `0..=K`, `K` the index of the `wanted`-th accepted one, and attempts of the same
    /// batch after `K` are not started (those already running are discarded). The attempts
    /// reported are still the same whatever the thread count; only the wasted work goes (with
    /// one thread, a batch of 4 whose first attempt is accepted costs one attempt, not four).
    /// Off by default: callers that use every attempt of a batch (Paper D's trials) keep them.
    pub stop_at_wanted: bool,
}

impl Default for SearchParams {
    fn default() -> Self {
        Self {
            wanted: 1,
            budget: Duration::from_secs(30),
            max_attempts: None,
            batch: 0,
            seed: 0,
            stop_at_wanted: false,
        }
    }
}

impl SearchParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), HftsError> {
        if self.wanted == 0 {
            return Err(HftsError::param("wanted", 0, "ask for at least one grasp"));
        }
        if self.budget.is_zero() {
            return Err(HftsError::param(
                "budget",
                "0 s",
                "the planner needs some time",
            ));
        }
        if self.max_attempts == Some(0) {
            return Err(HftsError::param("max_attempts", 0, "allow at least one"));
        }
        Ok(())
    }
}

/// One planning attempt.
#[derive(Debug, Clone)]
pub struct Attempt<C> {
    /// Its index (its random stream).
    pub index: usize,
    /// What the planner returned.
    pub outcome: PlanOutcome<C>,
    /// Time from the start of the search to the end of this attempt.
    pub finished: Duration,
}

/// The attempts of a search, in index order.
#[derive(Debug, Clone)]
pub struct SearchOutcome<C> {
    /// Every attempt made.
    pub attempts: Vec<Attempt<C>>,
    /// How many were accepted.
    pub accepted: usize,
    /// When the first accepted attempt finished.
    pub first_accepted: Option<Duration>,
    /// Wall time of the whole search.
    pub elapsed: Duration,
}

impl<C> SearchOutcome<C> {
    /// The accepted attempts, in index order.
    pub fn accepted(&self) -> impl Iterator<Item = &Attempt<C>> {
        self.attempts.iter().filter(|a| a.outcome.accepted)
    }
}

/// Plans until `search.wanted` grasps are accepted (see the module docs).
pub fn search<H>(
    space: &FingertipSpace,
    graph: &FingertipHierarchy,
    hand: &H,
    object: &H::Object,
    params: PlannerParams,
    search: &SearchParams,
) -> Result<SearchOutcome<H::Config>, HftsError>
where
    H: HandModel + Sync,
    H::Object: Sync,
    H::Config: Send,
{
    search.validate()?;
    params.validate()?;
    // Fails early (bad hierarchy, too few fingertips) rather than inside the batch.
    Planner::new(space, graph, hand, object, params)?;
    let t0 = Instant::now();
    let batch = if search.batch == 0 {
        search.wanted.max(4)
    } else {
        search.batch
    };
    let cap = search.max_attempts.unwrap_or(usize::MAX);
    let mut out = SearchOutcome {
        attempts: Vec::new(),
        accepted: 0,
        first_accepted: None,
        elapsed: Duration::ZERO,
    };
    let mut next = 0usize;
    while out.accepted < search.wanted && next < cap && (next == 0 || t0.elapsed() < search.budget)
    {
        let end = next.saturating_add(batch).min(cap);
        // With `stop_at_wanted`: each finished attempt's verdict (by offset in the batch), and
        // the batch offset past which nothing is needed any more.
        let need = search.wanted - out.accepted;
        let verdicts: Mutex<Vec<Option<bool>>> = Mutex::new(vec![None; end - next]);
        let cut = AtomicUsize::new(usize::MAX);
        let done: Vec<Option<Result<Attempt<H::Config>, HftsError>>> = (next..end)
            .into_par_iter()
            .map(|k| {
                if search.stop_at_wanted && k - next > cut.load(Ordering::Acquire) {
                    return None;
                }
                // The budget is spent: this attempt is not started, and nothing after it is
                // reported (the outcome stays a prefix of the attempts).
                if k > 0 && t0.elapsed() >= search.budget {
                    return None;
                }
                let run = || -> Result<Attempt<H::Config>, HftsError> {
                    let mut pl = Planner::new(space, graph, hand, object, params)?;
                    let mut rng = task_rng(search.seed, k as u64);
                    let outcome = pl.plan(&mut rng)?;
                    Ok(Attempt {
                        index: k,
                        outcome,
                        finished: t0.elapsed(),
                    })
                };
                let a = run();
                if search.stop_at_wanted {
                    match &a {
                        // The search ends with this error unless an earlier attempt completes
                        // it first: nothing after it is needed.
                        Err(_) => {
                            cut.fetch_min(k - next, Ordering::AcqRel);
                        }
                        Ok(at) => {
                            let mut v = verdicts.lock().unwrap_or_else(|e| e.into_inner());
                            v[k - next] = Some(at.outcome.accepted);
                            let mut n = 0;
                            for (i, x) in v.iter().enumerate() {
                                match x {
                                    None => break,
                                    Some(true) => {
                                        n += 1;
                                        if n >= need {
                                            cut.fetch_min(i, Ordering::AcqRel);
                                            break;
                                        }
                                    }
                                    Some(false) => {}
                                }
                            }
                        }
                    }
                }
                Some(a)
            })
            .collect();
        next = end;
        let cut = cut.into_inner();
        for (i, a) in done.into_iter().enumerate() {
            if search.stop_at_wanted && i > cut {
                break;
            }
            let Some(a) = a else { break };
            let a = a?;
            if a.outcome.accepted {
                out.accepted += 1;
                out.first_accepted = Some(
                    out.first_accepted
                        .map_or(a.finished, |f: Duration| f.min(a.finished)),
                );
            }
            out.attempts.push(a);
        }
    }
    out.elapsed = t0.elapsed();
    Ok(out)
}
