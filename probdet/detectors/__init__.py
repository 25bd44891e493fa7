"""Moving-people detectors behind one protocol (DESIGN.md): ``det.step(frame) -> detections``."""

from probdet.detectors.base import Detection, Detector, Frame, detector_names, make_detector

__all__ = ["Detection", "Detector", "Frame", "make_detector", "detector_names"]
