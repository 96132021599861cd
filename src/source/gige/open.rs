//! Opening the camera: by address (or id), its features set from
//! `[source.gige]`, its stream started into preallocated buffers; and what
//! an error while opening means (retry, or a configuration the camera
//! refuses).

use std::net::{IpAddr, Ipv4Addr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use aravis::prelude::*;
use aravis::{
    Camera, DeviceError, GcError, GvDevice, GvStream, GvStreamOption, GvStreamPacketResend,
    GvStreamSocketBuffer, RangeCheckPolicy,
};
use glib::prelude::*;

use super::link::{CameraIdentity, Link};
use crate::source::gige_config::GigeConfig;

/// GVCP port: used to find the local interface that routes to the camera.
const GVCP_PORT: u16 = 3956;

/// Why a camera could not be opened.
#[derive(Debug, Clone)]
pub(super) enum OpenError {
    /// The camera does not answer (yet): retry.
    Unreachable(String),
    /// The camera answers but refuses the configuration (a feature it lacks
    /// or a value it rejects): retrying cannot help.
    Rejected(String),
}

/// Whether an Aravis error means "the camera refuses this" rather than
/// "the camera is not there".
fn is_rejection(e: &glib::Error) -> bool {
    if e.kind::<GcError>().is_some() {
        return true;
    }
    matches!(
        e.kind::<DeviceError>(),
        Some(
            DeviceError::WrongFeature
                | DeviceError::FeatureNotFound
                | DeviceError::InvalidParameter
                | DeviceError::ProtocolErrorNotImplemented
                | DeviceError::ProtocolErrorInvalidParameter
                | DeviceError::ProtocolErrorInvalidAddress
                | DeviceError::ProtocolErrorWriteProtect
        )
    )
}

/// Wraps an error from setting `feature` (configured as `key`).
fn feature_error(feature: &str, key: &str, e: glib::Error) -> OpenError {
    let msg = format!("camera feature `{feature}` (source.gige.{key}): {e}");
    if is_rejection(&e) {
        OpenError::Rejected(msg)
    } else {
        OpenError::Unreachable(msg)
    }
}

/// The local address from which the kernel would reach `camera` (no packet
/// is sent: connecting a UDP socket only chooses the route).
fn route_to(camera: Ipv4Addr) -> Result<Ipv4Addr, String> {
    let s = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).map_err(|e| e.to_string())?;
    s.connect((camera, GVCP_PORT))
        .map_err(|e| format!("no route to {camera}: {e}"))?;
    match s.local_addr().map_err(|e| e.to_string())?.ip() {
        IpAddr::V4(a) => Ok(a),
        IpAddr::V6(a) => Err(format!("route to {camera} is over IPv6 ({a})")),
    }
}

/// Opens, configures and starts the camera.
pub(super) fn open(cfg: &GigeConfig) -> Result<Link, OpenError> {
    let unreachable = |what: &str, e: glib::Error| OpenError::Unreachable(format!("{what}: {e}"));
    let (camera, address) = if let Some(addr) = &cfg.address {
        let camera_ip: Ipv4Addr = addr
            .parse()
            .map_err(|_| OpenError::Rejected(format!("`{addr}` is not an IPv4 address")))?;
        let local = match &cfg.interface_address {
            Some(a) => a
                .parse()
                .map_err(|_| OpenError::Rejected(format!("`{a}` is not an IPv4 address")))?,
            None => route_to(camera_ip).map_err(OpenError::Unreachable)?,
        };
        let device = GvDevice::new(
            &gio::InetAddress::from(IpAddr::V4(local)),
            &gio::InetAddress::from(IpAddr::V4(camera_ip)),
        )
        .map_err(|e| unreachable("open", e))?;
        let camera = Camera::with_device(&device).map_err(|e| unreachable("open", e))?;
        (camera, addr.clone())
    } else {
        let id = cfg.id.clone().unwrap_or_default();
        let camera = Camera::new(Some(&id)).map_err(|e| unreachable("open", e))?;
        (camera, id)
    };
    camera.set_range_check_policy(RangeCheckPolicy::Enable);

    // A camera left streaming by a killed client keeps its old stream
    // destination; stop it before configuring.
    camera
        .stop_acquisition()
        .map_err(|e| unreachable("AcquisitionStop", e))?;

    let control_lost = Arc::new(AtomicBool::new(false));
    if let Some(device) = camera.device() {
        let flag = Arc::clone(&control_lost);
        device.connect_control_lost(move |_| flag.store(true, Ordering::Release));
    }

    configure(&camera, cfg)?;

    if camera.is_gv_device() {
        camera.gv_set_stream_options(if cfg.packet_socket {
            GvStreamOption::NONE
        } else {
            GvStreamOption::PACKET_SOCKET_DISABLED
        });
        match cfg.packet_size {
            Some(p) => camera
                .gv_set_packet_size(p as i32)
                .map_err(|e| feature_error("GevSCPSPacketSize", "packet_size", e))?,
            None => {
                if let Err(e) = camera.gv_auto_packet_size() {
                    tracing::warn!("packet size negotiation failed, keeping the camera's: {e}");
                }
            }
        }
    }

    let (_, _, width, height) = camera.region().map_err(|e| unreachable("region", e))?;
    let pixel_format = camera
        .pixel_format_as_string()
        .map_err(|e| unreachable("PixelFormat", e))?
        .to_string();
    if pixel_format != cfg.pixel_format.genicam() {
        return Err(OpenError::Rejected(format!(
            "camera feature `PixelFormat` (source.gige.pixel_format): camera streams {pixel_format}, configured {}",
            cfg.pixel_format.genicam()
        )));
    }
    let payload = camera
        .payload()
        .map_err(|e| unreachable("PayloadSize", e))? as usize;
    let identity = CameraIdentity {
        vendor: camera
            .vendor_name()
            .map(|s| s.to_string())
            .unwrap_or_default(),
        model: camera
            .model_name()
            .map(|s| s.to_string())
            .unwrap_or_default(),
        serial: camera
            .device_serial_number()
            .map(|s| s.to_string())
            .unwrap_or_default(),
        address,
        width: width as u32,
        height: height as u32,
        pixel_format,
        packet_size: if camera.is_gv_device() {
            camera.gv_get_packet_size().unwrap_or(0)
        } else {
            0
        },
    };

    let stream = camera
        .create_stream()
        .map_err(|e| unreachable("stream", e))?;
    if let Some(gv) = stream.downcast_ref::<GvStream>() {
        // Aravis' "auto" is one frame, which a burst overflows as soon as
        // the receiving thread is descheduled; two frames absorb that.
        let bytes = cfg
            .socket_buffer_bytes
            .map(|b| b as usize)
            .unwrap_or(2 * payload)
            .min(i32::MAX as usize);
        gv.set_socket_buffer(GvStreamSocketBuffer::Fixed);
        gv.set_socket_buffer_size(bytes as i32);
        gv.set_packet_resend(if cfg.packet_resend {
            GvStreamPacketResend::Always
        } else {
            GvStreamPacketResend::Never
        });
        gv.set_packet_timeout(cfg.packet_timeout_ms.saturating_mul(1000));
        gv.set_frame_retention(cfg.frame_retention_ms.saturating_mul(1000));
    }
    for _ in 0..cfg.buffers {
        stream.push_buffer(aravis::Buffer::new_allocate(payload));
    }
    camera
        .start_acquisition()
        .map_err(|e| unreachable("AcquisitionStart", e))?;
    Ok(Link {
        stream,
        camera,
        control_lost,
        identity,
        format: cfg.pixel_format,
        // The first frame gets a second's grace beyond the watchdog.
        last_buffer: Instant::now() + Duration::from_secs(1),
        delivered: false,
        last_frame_id: None,
    })
}

/// Sets the configured features, in an order cameras accept: format and
/// region first (they change the payload), then exposure, gain, frame rate,
/// trigger, then the open `features` table.
fn configure(camera: &Camera, cfg: &GigeConfig) -> Result<(), OpenError> {
    camera
        .set_pixel_format_from_string(cfg.pixel_format.genicam())
        .map_err(|e| feature_error("PixelFormat", "pixel_format", e))?;
    // Offsets to 0 first, so that a larger width or height fits.
    if cfg.offset_x.is_some() || cfg.width.is_some() {
        set_int(camera, "OffsetX", "offset_x", 0)?;
    }
    if cfg.offset_y.is_some() || cfg.height.is_some() {
        set_int(camera, "OffsetY", "offset_y", 0)?;
    }
    if let Some(w) = cfg.width {
        set_int(camera, "Width", "width", i64::from(w))?;
    }
    if let Some(h) = cfg.height {
        set_int(camera, "Height", "height", i64::from(h))?;
    }
    if let Some(x) = cfg.offset_x {
        set_int(camera, "OffsetX", "offset_x", i64::from(x))?;
    }
    if let Some(y) = cfg.offset_y {
        set_int(camera, "OffsetY", "offset_y", i64::from(y))?;
    }
    if let Some(t) = cfg.exposure_time_us {
        camera
            .set_exposure_time(t)
            .map_err(|e| feature_error("ExposureTime", "exposure_time_us", e))?;
    }
    if let Some(g) = cfg.gain {
        camera
            .set_gain(g)
            .map_err(|e| feature_error("Gain", "gain", e))?;
    }
    if let Some(f) = cfg.frame_rate_hz {
        camera
            .set_frame_rate(f)
            .map_err(|e| feature_error("AcquisitionFrameRate", "frame_rate_hz", e))?;
    }
    if let Some(m) = &cfg.trigger_mode {
        set_string(camera, "TriggerMode", "trigger_mode", m)?;
    }
    if let Some(s) = &cfg.trigger_source {
        set_string(camera, "TriggerSource", "trigger_source", s)?;
    }
    for (name, value) in &cfg.features {
        set_feature(camera, name, value)?;
    }
    Ok(())
}

fn require_feature(camera: &Camera, feature: &str, key: &str) -> Result<(), OpenError> {
    match camera.device().and_then(|d| d.feature(feature)) {
        Some(_) => Ok(()),
        None => Err(OpenError::Rejected(format!(
            "camera feature `{feature}` (source.gige.{key}): the camera has no such feature"
        ))),
    }
}

fn set_int(camera: &Camera, feature: &str, key: &str, v: i64) -> Result<(), OpenError> {
    require_feature(camera, feature, key)?;
    if let Ok((lo, hi)) = camera.integer_bounds(feature) {
        if v < lo || v > hi {
            return Err(OpenError::Rejected(format!(
                "camera feature `{feature}` (source.gige.{key}): {v} is outside {lo}..={hi}"
            )));
        }
    }
    camera
        .set_integer(feature, v)
        .map_err(|e| feature_error(feature, key, e))
}

fn set_string(camera: &Camera, feature: &str, key: &str, v: &str) -> Result<(), OpenError> {
    require_feature(camera, feature, key)?;
    camera
        .set_string(feature, v)
        .map_err(|e| feature_error(feature, key, e))
}

/// One entry of the open `features` table, by the TOML value's type (an
/// integer given for a float feature is set as a float).
fn set_feature(camera: &Camera, name: &str, value: &toml::Value) -> Result<(), OpenError> {
    let key = format!("features.{name}");
    require_feature(camera, name, &key)?;
    let is_float = camera
        .device()
        .and_then(|d| d.feature(name))
        .map(|n| n.is::<aravis::GcFloat>())
        .unwrap_or(false);
    let result = match value {
        toml::Value::Integer(i) if is_float => camera.set_float(name, *i as f64),
        toml::Value::Integer(i) => camera.set_integer(name, *i),
        toml::Value::Float(f) => camera.set_float(name, *f),
        toml::Value::Boolean(b) => camera.set_boolean(name, *b),
        toml::Value::String(s) => camera.set_string(name, s),
        other => {
            return Err(OpenError::Rejected(format!(
                "camera feature `{name}` (source.gige.{key}): a {} is not a feature value",
                other.type_str()
            )))
        }
    };
    result.map_err(|e| feature_error(name, &key, e))
}
