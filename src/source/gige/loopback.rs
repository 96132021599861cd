//! A GigE Vision camera on 127.0.0.1, in this process: Aravis' own
//! simulator (`ArvGvFakeCamera`) speaking real GVCP and GVSP over UDP, whose
//! frames are images we choose. For tests, benchmarks and demos of the
//! `gige` source without a camera.
//!
//! Only one can listen on 127.0.0.1:3956 at a time (per machine):
//! [`LoopbackCamera::start`] checks that the port is free first.

use std::ffi::{c_void, CString};
use std::net::{Ipv4Addr, UdpSocket};
use std::sync::atomic::{AtomicU64, Ordering};

use image::GrayImage;

/// The address the camera listens on.
pub const ADDRESS: &str = "127.0.0.1";
/// The GVCP (control) port.
pub const GVCP_PORT: u16 = 3956;

// Registers of Aravis' fake camera (arvfakecamera.h).
const REG_SENSOR_WIDTH: u32 = 0x11c;
const REG_SENSOR_HEIGHT: u32 = 0x118;
const REG_WIDTH: u32 = 0x100;
const REG_HEIGHT: u32 = 0x104;
const REG_FRAME_PERIOD_US: u32 = 0x138;

const PFNC_MONO8: u32 = 0x0108_0001;
const PFNC_MONO16: u32 = 0x0110_0007;

/// Whether nothing listens on 127.0.0.1:3956 (UDP).
pub fn port_is_free() -> bool {
    UdpSocket::bind((Ipv4Addr::LOCALHOST, GVCP_PORT)).is_ok()
}

/// What the fill callback reads: the scenes, cycled frame by frame.
struct Scenes {
    images: Vec<GrayImage>,
    filled: AtomicU64,
}

/// Called by the simulator's thread for every frame: copies the next scene
/// into the buffer. Mono16 gets the scene in the high byte and a constant
/// low byte (which an 8-bit shift must drop).
unsafe extern "C" fn fill(
    buffer: *mut aravis_sys::ArvBuffer,
    data: *mut c_void,
    _exposure_us: u32,
    _gain: u32,
    pixel_format: aravis_sys::ArvPixelFormat,
) {
    // SAFETY: `data` is the `Scenes` the camera was created with; it lives
    // until after the simulator (and so this callback) is gone.
    let scenes = &*(data as *const Scenes);
    let n = scenes.filled.fetch_add(1, Ordering::AcqRel);

    let scene = &scenes.images[(n % scenes.images.len() as u64) as usize];
    // `arv_buffer_get_data` reports the received size, still 0 while the
    // simulator fills; the writable size is the payload the simulator
    // checked the buffer against before calling us: width × height × bytes
    // per pixel, from the image fields it has just set.
    let dst = aravis_sys::arv_buffer_get_data(buffer, std::ptr::null_mut()) as *mut u8;
    let (w, h) = (
        aravis_sys::arv_buffer_get_image_width(buffer),
        aravis_sys::arv_buffer_get_image_height(buffer),
    );
    let bytes_per_pixel = match pixel_format {
        PFNC_MONO8 => 1,
        PFNC_MONO16 => 2,
        _ => return,
    };
    if dst.is_null() || w <= 0 || h <= 0 {
        return;
    }
    // SAFETY: the simulator allocated at least its payload, which is this.
    let dst = std::slice::from_raw_parts_mut(dst, w as usize * h as usize * bytes_per_pixel);
    let src = scene.as_raw();
    match pixel_format {
        PFNC_MONO8 => {
            let k = src.len().min(dst.len());
            dst[..k].copy_from_slice(&src[..k]);
        }
        PFNC_MONO16 => {
            for (d, &s) in dst.chunks_exact_mut(2).zip(src) {
                d[0] = 0x5a;
                d[1] = s;
            }
        }
        _ => {}
    }
}

/// A running simulator. Dropping it stops it.
pub struct LoopbackCamera {
    gv: *mut aravis_sys::ArvGvFakeCamera,
    scenes: *mut Scenes,
    serial: String,
    width: u32,
    height: u32,
}

// SAFETY: the simulator runs on its own thread; this handle only writes its
// registers (which Aravis guards) and unrefs it on drop.
unsafe impl Send for LoopbackCamera {}

impl LoopbackCamera {
    /// Starts a simulator with serial number `serial` on 127.0.0.1 whose
    /// frames are `scenes` in turn (all of one size, which becomes the sensor
    /// size and the default region).
    pub fn start(serial: &str, scenes: Vec<GrayImage>) -> Result<Self, String> {
        let first = scenes.first().ok_or("no scenes")?;
        let (width, height) = first.dimensions();
        if scenes.iter().any(|s| s.dimensions() != (width, height)) {
            return Err("the scenes differ in size".into());
        }
        if serial.is_empty() || serial.len() >= 16 {
            return Err(format!("serial `{serial}` must have 1 to 15 characters"));
        }
        if !port_is_free() {
            return Err(format!(
                "{ADDRESS}:{GVCP_PORT} is in use (another GigE Vision camera is listening)"
            ));
        }
        let iface = CString::new(ADDRESS).expect("no NUL");
        let c_serial = CString::new(serial).map_err(|_| "serial contains NUL")?;
        let scenes = Box::into_raw(Box::new(Scenes {
            images: scenes,
            filled: AtomicU64::new(0),
        }));
        // SAFETY: plain constructor calls; the result is checked for NULL.
        let gv = unsafe { aravis_sys::arv_gv_fake_camera_new(iface.as_ptr(), c_serial.as_ptr()) };
        let running =
            !gv.is_null() && unsafe { aravis_sys::arv_gv_fake_camera_is_running(gv) } != 0;
        if !running {
            unsafe {
                if !gv.is_null() {
                    glib::gobject_ffi::g_object_unref(gv as *mut _);
                }
                drop(Box::from_raw(scenes));
            }
            return Err(format!("the simulator did not start on {ADDRESS}"));
        }
        let cam = LoopbackCamera {
            gv,
            scenes,
            serial: serial.to_string(),
            width,
            height,
        };
        unsafe {
            let fake = cam.fake();
            aravis_sys::arv_fake_camera_set_fill_pattern(fake, Some(fill), scenes as *mut c_void);
            // The sensor registers default to 2048×2048; raise them to the
            // scenes' size so that a full Manta frame (2452×2056) fits.
            aravis_sys::arv_fake_camera_write_register(fake, REG_SENSOR_WIDTH, width);
            aravis_sys::arv_fake_camera_write_register(fake, REG_SENSOR_HEIGHT, height);
            aravis_sys::arv_fake_camera_write_register(fake, REG_WIDTH, width);
            aravis_sys::arv_fake_camera_write_register(fake, REG_HEIGHT, height);
        }
        Ok(cam)
    }

    fn fake(&self) -> *mut aravis_sys::ArvFakeCamera {
        // SAFETY: `gv` is a live simulator.
        unsafe { aravis_sys::arv_gv_fake_camera_get_fake_camera(self.gv) }
    }

    /// Sets the frame rate (the source's `frame_rate_hz` does the same over GVCP).
    pub fn set_frame_rate(&self, hz: f64) {
        let period = (1e6 / hz).round() as u32;
        // SAFETY: a register write on a live simulator.
        unsafe {
            aravis_sys::arv_fake_camera_write_register(self.fake(), REG_FRAME_PERIOD_US, period)
        };
    }

    /// The serial number the camera reports.
    pub fn serial(&self) -> &str {
        &self.serial
    }

    /// The sensor size.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Frames the simulator has filled (and then sent) so far.
    pub fn frames_sent(&self) -> u64 {
        // SAFETY: `scenes` lives as long as `self`.
        unsafe { (*self.scenes).filled.load(Ordering::Acquire) }
    }

    /// The scene the `n`-th sent frame (from 0) carried.
    pub fn scene(&self, n: u64) -> &GrayImage {
        // SAFETY: `scenes` lives as long as `self`.
        let images = unsafe { &(*self.scenes).images };
        &images[(n % images.len() as u64) as usize]
    }
}

impl Drop for LoopbackCamera {
    fn drop(&mut self) {
        // SAFETY: unref stops and joins the simulator's thread, after which
        // nothing calls `fill` and the scenes can go.
        unsafe {
            glib::gobject_ffi::g_object_unref(self.gv as *mut _);
            drop(Box::from_raw(self.scenes));
        }
    }
}
