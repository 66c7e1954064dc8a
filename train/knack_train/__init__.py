"""Trainer for knack's rule-inference network.

Reads the datasets `knack generate` writes (features, clouds and PointNet++ indices are
computed in Rust and only read here), trains the paper's two-branch network, and exports an
ONNX model that `knack infer` / `knack eval` run with tract.
"""
