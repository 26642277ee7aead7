"""The Chu et al. (2018) style grasp detector: torchvision Faster R-CNN whose RPN proposes axis-aligned
grasp boxes and whose second stage classifies the angle into ``angle_bins`` classes and refines the box."""
