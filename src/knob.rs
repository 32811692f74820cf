//! The settings a user can change, by the name the command line gives
//! them. Messages that say what to raise or pass name a [`Knob`]: this is
//! the one place the library spells a flag (tests/invariants.rs refuses a
//! `--flag` in any other string of the library, and the CLI's unit tests
//! check every name here against its own flags).

use std::fmt;

/// A command-line setting named in messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Knob {
    /// Time limit per solver query (`Settings::timeout`).
    Timeout,
    /// Time limit for the whole run's solver work.
    TimeLimit,
    /// Solver threads.
    Jobs,
    /// The report format of a command.
    Format,
    /// Largest BehaviorTree.CPP tree imported, in nodes.
    MaxNodes,
    /// Read stateful BT.CPP nodes as their reactive counterparts.
    TreatAsReactive,
    /// Write a leaves file to fill in.
    Scaffold,
    /// The leaves file of an import.
    Leaves,
    /// Warnings fail the gate too.
    Strict,
}

impl Knob {
    /// Every knob.
    pub const ALL: [Knob; 9] = [
        Knob::Timeout,
        Knob::TimeLimit,
        Knob::Jobs,
        Knob::Format,
        Knob::MaxNodes,
        Knob::TreatAsReactive,
        Knob::Scaffold,
        Knob::Leaves,
        Knob::Strict,
    ];

    /// The long flag, without its dashes.
    pub fn long(self) -> &'static str {
        match self {
            Knob::Timeout => "timeout",
            Knob::TimeLimit => "time-limit",
            Knob::Jobs => "jobs",
            Knob::Format => "format",
            Knob::MaxNodes => "max-nodes",
            Knob::TreatAsReactive => "treat-as-reactive",
            Knob::Scaffold => "scaffold",
            Knob::Leaves => "leaves",
            Knob::Strict => "strict",
        }
    }
}

/// The flag as typed: `--time-limit`.
impl fmt::Display for Knob {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "--{}", self.long())
    }
}
