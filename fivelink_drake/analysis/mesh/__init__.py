"""Building a mesh (Section IV-B): its config (`config`), the metric (`metric`), the guided
growth (`guide`, `build`), where the steps run (`executors`), the ``.npz`` artifact and its
provenance (`artifact`), and its quasi-2-D structure (`structure`). Imports `chain` only."""
