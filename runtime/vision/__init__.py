"""Vision (the paper's §3): colortable, label images A and B, colortable training.

labels.py (label bits and display colours), colortable.py (the LUT and its .raw/.toml files),
label.py (label A, label B, colour counts), train.py (training from labelled pixels),
shm_image.py (frames and label images in the vcm.image buffers).
"""
