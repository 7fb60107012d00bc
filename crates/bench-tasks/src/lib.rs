//! The crank course and the experiment definitions of the paper's section 4.
//!
//! It is filled in by the simulator and experiment issues.
