//! Real-time priority for a control loop's thread, where the host allows it.
//!
//! [`make_realtime`] puts the calling thread under `SCHED_FIFO` at the priority asked for,
//! locks the process's memory (`mlockall`, current and future: nothing the loop touches is
//! paged out or faulted in for the first time inside it; the buffers the runner reserves before
//! its loop are resident once allocated), and pre-faults [`STACK_PREFAULT`] bytes of the
//! thread's stack. What the host refused, and why, is in the returned [`Realtime`]: the caller
//! prints [`Realtime::note`] (one line) and records it with the trial.
//!
//! Memory is locked only where that cannot make a later allocation fail: with `CAP_IPC_LOCK`
//! (root) or an unlimited `RLIMIT_MEMLOCK`. Under a finite limit, `mlockall(MCL_FUTURE)` would
//! turn the process's first allocation past it into an out-of-memory abort.

use std::ops::RangeInclusive;
use std::sync::OnceLock;

use rustix::process::{Resource, getrlimit};
use thread_priority::{
    RealtimeThreadSchedulePolicy, ScheduleParams, ThreadPriority, ThreadSchedulePolicy,
    set_thread_priority_and_policy, thread_native_id,
};

/// The `SCHED_FIFO` priority asked for unless told otherwise (`chrt -f 50`'s; the kernel's
/// threaded interrupt handlers run at 50, so the loop does not pre-empt them).
pub const DEFAULT_PRIORITY: u8 = 50;

/// The priorities `SCHED_FIFO` takes on Linux.
pub const PRIORITIES: RangeInclusive<u8> = 1..=99;

/// Bytes of the calling thread's stack touched by [`make_realtime`], so that the loop's calls
/// do not fault it in (256 KiB: far more than the controller's cycle uses, well within a
/// thread's 2 MiB).
pub const STACK_PREFAULT: usize = 256 * 1024;

/// What a thread got of real-time priority.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Realtime {
    /// The `SCHED_FIFO` priority asked for; `None`: not asked (`--no-rt`).
    pub requested: Option<u8>,
    /// The thread runs under `SCHED_FIFO` at that priority.
    pub fifo: bool,
    /// The process's memory is locked (`mlockall`, current and future).
    pub memory_locked: bool,
    /// Bytes of the thread's stack pre-faulted.
    pub stack_prefaulted_bytes: usize,
    /// What the host refused, and why (empty when all was granted or nothing asked).
    pub refused: Vec<String>,
}

impl Realtime {
    /// Nothing asked for (`--no-rt`).
    pub fn off() -> Self {
        Self {
            requested: None,
            fifo: false,
            memory_locked: false,
            stack_prefaulted_bytes: 0,
            refused: Vec::new(),
        }
    }

    /// Whether the thread has what was asked for.
    pub fn granted(&self) -> bool {
        self.refused.is_empty()
    }

    /// One line for the user when the host refused: `who` (`the control loop`) runs without
    /// real-time priority, and why. `None` when granted or not asked.
    pub fn note(&self, who: &str) -> Option<String> {
        if self.granted() {
            return None;
        }
        let without = if self.fifo {
            "with real-time priority but"
        } else {
            "without real-time priority:"
        };
        Some(format!(
            "vena: {who} runs {without} {} (--no-rt to not ask)",
            self.refused.join("; ")
        ))
    }
}

/// Puts the calling thread under `SCHED_FIFO` at `priority` (`None`: does nothing), locks the
/// process's memory and pre-faults the thread's stack; never fails, says what was refused.
pub fn make_realtime(priority: Option<u8>) -> Realtime {
    let Some(priority) = priority else {
        return Realtime::off();
    };
    let mut rt = Realtime {
        requested: Some(priority),
        ..Realtime::off()
    };
    match fifo(priority) {
        Ok(()) => rt.fifo = true,
        Err(why) => rt.refused.push(why),
    }
    match lock_memory() {
        Ok(()) => rt.memory_locked = true,
        Err(why) => rt.refused.push(why.clone()),
    }
    prefault_stack();
    rt.stack_prefaulted_bytes = STACK_PREFAULT;
    rt
}

/// Returns the calling thread to the normal policy (`SCHED_OTHER`) at its nice value, after a
/// loop: the threads it starts later do not inherit its priority.
///
/// # Errors
/// Why not (the OS refused, or no priority maps to the thread's nice value).
pub fn leave_realtime() -> Result<(), String> {
    let policy = ThreadSchedulePolicy::Normal(thread_priority::NormalThreadSchedulePolicy::Other);
    let nice = rustix::process::getpriority_process(None)
        .map_err(|e| format!("reading the thread's nice value: {e}"))?;
    // The crate maps 0..=99 onto nice values: the one that gives this thread's, or else the
    // nearest weaker (a thread may always lower its own priority).
    let mapped = |p: u8| {
        let p = ThreadPriority::Crossplatform(p.try_into().ok()?);
        Some((p, p.to_posix(policy).ok()?))
    };
    let (priority, _) = (0..=99u8)
        .filter_map(mapped)
        .filter(|&(_, n)| n >= nice)
        .min_by_key(|&(_, n)| n)
        .ok_or_else(|| format!("no normal priority for nice {nice}"))?;
    set_thread_priority_and_policy(thread_native_id(), priority, policy)
        .map_err(|e| format!("back to SCHED_OTHER: {e}"))
}

/// `SCHED_FIFO` at `priority` for the calling thread.
fn fifo(priority: u8) -> Result<(), String> {
    if !PRIORITIES.contains(&priority) {
        return Err(format!(
            "SCHED_FIFO priority {priority} is out of range: must be {}..{}",
            PRIORITIES.start(),
            PRIORITIES.end()
        ));
    }
    let params = ScheduleParams {
        sched_priority: i32::from(priority),
    };
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::from_posix(params),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| {
        let os = match e {
            thread_priority::Error::OS(code) => std::io::Error::from_raw_os_error(code).to_string(),
            e => e.to_string(),
        };
        let limit = match getrlimit(Resource::Rtprio).current {
            None => "unlimited".to_owned(),
            Some(n) => n.to_string(),
        };
        format!(
            "SCHED_FIFO {priority} refused ({os}): it needs CAP_SYS_NICE (root) or an \
             RLIMIT_RTPRIO of {priority} or more (`ulimit -r` is {limit})"
        )
    })
}

/// Locks the process's memory, once per process (later calls return the first's result).
///
/// # Errors
/// Why not: a finite `RLIMIT_MEMLOCK` without `CAP_IPC_LOCK`, or `mlockall` failed.
pub fn lock_memory() -> Result<(), String> {
    static LOCKED: OnceLock<Result<(), String>> = OnceLock::new();
    LOCKED.get_or_init(lock_all).clone()
}

fn lock_all() -> Result<(), String> {
    let may_lock = rustix::thread::capabilities(None).is_ok_and(|c| {
        c.effective
            .contains(rustix::thread::CapabilitySet::IPC_LOCK)
    });
    if let (false, Some(limit)) = (may_lock, getrlimit(Resource::Memlock).current) {
        return Err(format!(
            "memory not locked: RLIMIT_MEMLOCK is {} kB without CAP_IPC_LOCK, and locking future \
             memory under it could make an allocation fail (`ulimit -l unlimited`, or \
             CAP_IPC_LOCK)",
            limit / 1024
        ));
    }
    rustix::mm::mlockall(rustix::mm::MlockAllFlags::CURRENT | rustix::mm::MlockAllFlags::FUTURE)
        .map_err(|e| format!("memory not locked: mlockall: {e}"))
}

/// Writes [`STACK_PREFAULT`] bytes of the stack below the caller, so its pages are mapped.
#[inline(never)]
fn prefault_stack() {
    let mut page = [0u8; STACK_PREFAULT];
    std::hint::black_box(&mut page);
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn not_asked_is_off_and_silent() {
        let rt = make_realtime(None);
        assert_eq!(rt, Realtime::off());
        assert!(rt.granted());
        assert_eq!(rt.note("the control loop"), None);
    }

    #[test]
    fn asked_it_is_granted_or_says_why() {
        // In a thread of its own: the test harness's threads keep their policy.
        let rt = std::thread::spawn(|| {
            let rt = make_realtime(Some(DEFAULT_PRIORITY));
            let policy = thread_priority::thread_schedule_policy().unwrap();
            let fifo = policy == ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
            // What it says is what the thread has.
            assert_eq!(rt.fifo, fifo, "{rt:?} {policy:?}");
            rt
        })
        .join()
        .unwrap();
        assert_eq!(rt.requested, Some(50));
        assert_eq!(rt.stack_prefaulted_bytes, STACK_PREFAULT);
        assert_eq!(rt.granted(), rt.fifo && rt.memory_locked, "{rt:?}");
        if !rt.fifo {
            assert!(
                rt.refused[0].starts_with("SCHED_FIFO 50 refused ("),
                "{rt:?}"
            );
        }
        match rt.note("the control loop") {
            None => assert!(rt.granted()),
            Some(line) => {
                assert!(!line.contains('\n'), "{line}");
                assert!(line.starts_with("vena: the control loop runs "), "{line}");
                assert!(line.contains(&rt.refused[0]), "{line}");
            }
        }
    }

    #[test]
    fn a_thread_leaves_realtime_at_its_nice_value() {
        std::thread::spawn(|| {
            let nice = rustix::process::getpriority_process(None).unwrap();
            let rt = make_realtime(Some(DEFAULT_PRIORITY));
            leave_realtime().unwrap();
            let normal =
                ThreadSchedulePolicy::Normal(thread_priority::NormalThreadSchedulePolicy::Other);
            assert_eq!(
                thread_priority::thread_schedule_policy().unwrap(),
                normal,
                "{rt:?}"
            );
            assert_eq!(rustix::process::getpriority_process(None).unwrap(), nice);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_priority_out_of_range_is_refused_with_the_range() {
        let rt = std::thread::spawn(|| make_realtime(Some(0)))
            .join()
            .unwrap();
        assert!(!rt.fifo);
        assert_eq!(
            rt.refused[0],
            "SCHED_FIFO priority 0 is out of range: must be 1..99"
        );
    }
}
