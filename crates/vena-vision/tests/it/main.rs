//! Integration tests of vena-vision.
