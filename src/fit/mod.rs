//! Fitting the model to an image, and tracking a video from a few labelled frames.
