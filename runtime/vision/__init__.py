"""Vision (the paper's §3): colortable, label images A and B, camera geometry, colortable training.

labels.py (label bits and display colours), colortable.py (the LUT and its .raw/.toml files),
label.py (label A, label B, colour counts), head_transform.py (camera pose from the measured
joints and IMU, pixel <-> ground projection, horizon), train.py (training from labelled pixels),
shm_image.py (frames and label images in the vcm.image buffers).
"""
