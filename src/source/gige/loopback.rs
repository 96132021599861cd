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
const REG_PIXEL_FORMAT: u32 = 0x128;

const PFNC_MONO8: u32 = 0x0108_0001;
const PFNC_MONO16: u32 = 0x0110_0007;

/// Whether nothing listens on 127.0.0.1:3956 (UDP). This binds the port for
/// a moment: to wait for another process to start listening, use
/// [`port_is_listened_on`], which cannot take the port from under it.
pub fn port_is_free() -> bool {
    UdpSocket::bind((Ipv4Addr::LOCALHOST, GVCP_PORT)).is_ok()
}

/// Whether a UDP socket is bound to port 3956 (on 127.0.0.1 or any
/// address), read from the kernel's socket table without touching the port.
/// Falls back to [`port_is_free`] where `/proc/net/udp` cannot be read.
pub fn port_is_listened_on() -> bool {
    match std::fs::read_to_string("/proc/net/udp") {
        Ok(table) => udp_table_has_port(&table, GVCP_PORT),
        Err(_) => !port_is_free(),
    }
}

/// Whether a `/proc/net/udp` table lists a socket bound to local `port`
/// on 127.0.0.1 or 0.0.0.0 (the `local_address` column is `ADDR:PORT` in hex).
fn udp_table_has_port(table: &str, port: u16) -> bool {
    let wanted = [
        format!("0100007F:{port:04X}"),
        format!("00000000:{port:04X}"),
    ];
    table
        .lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().nth(1))
        .any(|local| wanted.iter().any(|w| w == local))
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
    let dst = aravis_sys::arv_buffer_get_data(buffer, std::ptr::null_mut());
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

    /// Makes the camera misbehave, as one that another client reconfigures
    /// or a faulty one would: from its next frame on, each frame's GVSP leader
    /// announces `width × height` pixels in `format` (Mono8 or Mono16),
    /// whatever the client configured. The frames must not hold more bytes
    /// than those streaming started with (the simulator's buffer is that
    /// size). [`LoopbackCamera::restore_format`] undoes it.
    pub fn set_sent_format(
        &self,
        width: u32,
        height: u32,
        format: crate::source::gige_config::PixelFormatName,
    ) -> Result<(), String> {
        use crate::source::gige_config::PixelFormatName;
        let (code, bytes) = match format {
            PixelFormatName::Mono8 => (PFNC_MONO8, 1),
            PixelFormatName::Mono16 => (PFNC_MONO16, 2),
            other => {
                return Err(format!(
                    "the loopback camera cannot send {}",
                    other.genicam()
                ))
            }
        };
        if width == 0 || height == 0 || width * height * bytes > self.width * self.height {
            return Err(format!(
                "{width}×{height} {} does not fit the {}×{} Mono8 frames being sent",
                format.genicam(),
                self.width,
                self.height
            ));
        }
        // Size first, then format: the simulator reads the registers one by
        // one while it fills a frame, and every mix of old and new it can
        // see must fit its buffer (a frame that does not fit is not sent
        // as a frame at all).
        // SAFETY: register writes on a live simulator.
        unsafe {
            let fake = self.fake();
            aravis_sys::arv_fake_camera_write_register(fake, REG_WIDTH, width);
            aravis_sys::arv_fake_camera_write_register(fake, REG_HEIGHT, height);
            aravis_sys::arv_fake_camera_write_register(fake, REG_PIXEL_FORMAT, code);
        }
        Ok(())
    }

    /// Sends the scenes' size in Mono8 again: what the client configured,
    /// if it configured the camera as it started.
    pub fn restore_format(&self) {
        // SAFETY: register writes on a live simulator.
        unsafe {
            // Format first, then size (see `set_sent_format`).
            let fake = self.fake();
            aravis_sys::arv_fake_camera_write_register(fake, REG_PIXEL_FORMAT, PFNC_MONO8);
            aravis_sys::arv_fake_camera_write_register(fake, REG_WIDTH, self.width);
            aravis_sys::arv_fake_camera_write_register(fake, REG_HEIGHT, self.height);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_udp_table_is_read_by_local_port() {
        let table = "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode ref pointer drops\n\
                     \x20 12: 0100007F:0F74 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 1 2 0 0\n\
                     \x20 13: 00000000:1F90 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 1 2 0 0\n";
        assert!(udp_table_has_port(table, 3956));
        assert!(udp_table_has_port(table, 8080));
        assert!(!udp_table_has_port(table, 3957));
        // A remote port of 3956 (a client's socket) is not a listener.
        let client = "header\n 1: 0100007F:D431 0100007F:0F74 01 0 0 0 0 0 0 0\n";
        assert!(!udp_table_has_port(client, 3956));
    }
}
