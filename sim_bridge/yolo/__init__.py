"""The user's own detector: a YOLOv8 / YOLO11 ONNX export run by onnxruntime (docs/detectors.md)."""
