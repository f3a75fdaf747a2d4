//! Accuracy and cost measurement: ground truth, error metrics and GPU timings.
