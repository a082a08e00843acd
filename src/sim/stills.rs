//! Stills as the simulated camera takes them: the calibration views and the sheet images
//! of a dataset. The ideal camera gives grey PNGs through the sensor model; a camera with
//! a colour chain (the UVC preset) gives colour JPEGs at its MJPEG quality, through the
//! same chain ([`crate::sim::isp`]: mosaic, white balance, flicker, sharpening) as its
//! run videos, so a pipeline calibrates and finds its floor frame from the camera's own
//! kind of image.
//!
//! Uses the renderer, the ISP and io's image writer only.

use crate::io::OutputSet;
use crate::sim::isp::Isp;
use crate::sim::render::{render_still_linear, PlanarObject, RayMap};
use crate::sim::stand::StandConfig;
use crate::sim::uvc::CameraSettings;
use anyhow::Result;
use opencv::core::Mat;
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// The simulated camera taking stills.
pub struct StillCamera {
    /// The colour chain, for a camera that has one.
    isp: Option<Isp>,
    /// JPEG quality of a colour still.
    jpeg_quality: i32,
}

impl StillCamera {
    /// The camera of `settings` on `stand`.
    pub fn new(stand: &StandConfig, settings: &CameraSettings) -> Result<StillCamera> {
        let isp = match &settings.isp {
            Some(s) => {
                let cam = stand.camera();
                let gain = stand.sensor.gain_map(&cam);
                let (w, h) = (cam.width as usize, cam.height as usize);
                Some(Isp::new(s, &stand.sensor, w, h, &gain)?)
            }
            None => None,
        };
        Ok(StillCamera {
            isp,
            jpeg_quality: settings.jpeg_quality,
        })
    }

    /// The file extension of its stills: `png` (grey) or `jpg` (colour).
    pub fn extension(&self) -> &'static str {
        if self.isp.is_some() {
            "jpg"
        } else {
            "png"
        }
    }

    /// One still of `objects` (in the stand's floor frame), noise seeded by `seed`: 8-bit
    /// grey for the ideal camera, 8-bit BGR through the colour chain.
    pub fn shoot(
        &mut self,
        stand: &StandConfig,
        map: &RayMap,
        objects: &[PlanarObject],
        seed: u64,
    ) -> Result<Mat> {
        let Some(isp) = self.isp.as_mut() else {
            return stand.render_still_of(map, objects, seed);
        };
        let cam = stand.camera();
        let opts = stand.still_options(seed);
        let linear = render_still_linear(&cam, map, objects, &stand.floor_to_camera(), &opts)?;
        let bgr = isp.process(linear.data_typed::<f32>()?, 0.0, seed)?;
        Ok(Mat::from_slice(bgr)?
            .reshape(3, cam.height as i32)?
            .try_clone()?)
    }

    /// Writes `still` as `stem` with its extension into `set`; returns the path.
    pub fn write(&self, set: &OutputSet, stem: &Path, still: &Mat) -> Result<PathBuf> {
        let path = stem.with_extension(self.extension());
        crate::io::media::write_image(set, &path, still, self.jpeg_quality)?;
        Ok(path)
    }
}
