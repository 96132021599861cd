//! Discovery: the cameras that answer a GigE Vision broadcast (and USB3
//! Vision cameras), for `fibregrasp cameras`. It broadcasts on every network
//! interface, so nothing but that command calls it.

use serde::Serialize;

/// A camera found by discovery.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CameraInfo {
    /// Aravis device id (usable as `id`).
    pub id: String,
    /// Vendor name.
    pub vendor: String,
    /// Model name.
    pub model: String,
    /// Serial number.
    pub serial: String,
    /// Network address (usable as `address`), or the USB bus position.
    pub address: String,
    /// `GigEVision` or `USB3Vision`.
    pub protocol: String,
}

/// Lists reachable cameras. This broadcasts a GigE Vision discovery packet
/// on every network interface: never call it from a test.
pub fn list_cameras() -> Vec<CameraInfo> {
    fn s(p: *const std::os::raw::c_char) -> String {
        if p.is_null() {
            String::new()
        } else {
            unsafe { std::ffi::CStr::from_ptr(p) }
                .to_string_lossy()
                .into_owned()
        }
    }
    // SAFETY: Aravis' device list is global state; these calls only read
    // entries below the count it reports, from one thread at a time (the
    // `cameras` subcommand).
    unsafe {
        aravis_sys::arv_update_device_list();
        (0..aravis_sys::arv_get_n_devices())
            .map(|i| CameraInfo {
                id: s(aravis_sys::arv_get_device_id(i)),
                vendor: s(aravis_sys::arv_get_device_vendor(i)),
                model: s(aravis_sys::arv_get_device_model(i)),
                serial: s(aravis_sys::arv_get_device_serial_nbr(i)),
                address: s(aravis_sys::arv_get_device_address(i)),
                protocol: s(aravis_sys::arv_get_device_protocol(i)),
            })
            .collect()
    }
}
