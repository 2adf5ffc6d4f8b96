"""Detection from rendered pixels (issue 6): colour model, figures, keypoints, objects."""
