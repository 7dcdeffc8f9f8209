//! Synthetic RGB-D rooms with full ground truth.
