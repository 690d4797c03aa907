//! Analysis of test results (one test and several tests).
