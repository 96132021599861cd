//! `[source.gige]`: how to reach and configure a GigE Vision camera.
//!
//! Plain data with validation; it needs no Aravis, so a configuration can be
//! checked (and the key of a mistake named) even in a build without the
//! `gige` feature. The camera itself is in `source::gige`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::validate::{check, ipv4_addr, is_positive, ParamError};

/// The camera pixel formats the source accepts; everything is delivered as
/// 8-bit grey.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub enum PixelFormatName {
    /// 8 bits per pixel, delivered as is.
    Mono8,
    /// 12 bits in the low bits of a little-endian 16-bit word.
    Mono12,
    /// 12 bits, two pixels in three bytes (GigE Vision packing).
    Mono12Packed,
    /// 16 bits, little endian.
    Mono16,
}

impl PixelFormatName {
    /// The GenICam `PixelFormat` entry.
    pub fn genicam(self) -> &'static str {
        match self {
            PixelFormatName::Mono8 => "Mono8",
            PixelFormatName::Mono12 => "Mono12",
            PixelFormatName::Mono12Packed => "Mono12Packed",
            PixelFormatName::Mono16 => "Mono16",
        }
    }

    /// Significant bits per pixel.
    pub fn bits(self) -> u32 {
        match self {
            PixelFormatName::Mono8 => 8,
            PixelFormatName::Mono12 | PixelFormatName::Mono12Packed => 12,
            PixelFormatName::Mono16 => 16,
        }
    }
}

/// How deeper-than-8-bit pixels become 8 bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToEightBits {
    /// `value >> shift`, saturated at 255.
    Shift(u32),
    /// `lo..=hi` mapped linearly onto `0..=255`, clamped outside.
    Range {
        /// Raw value that becomes 0.
        lo: u16,
        /// Raw value that becomes 255.
        hi: u16,
    },
}

/// The `[source.gige]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GigeConfig {
    /// The camera's IPv4 address. Opening by address sends nothing but
    /// unicast packets to the camera, so it is preferred to `id`.
    pub address: Option<String>,
    /// Aravis device id (`vendor-serial`), or serial number; opening by id
    /// broadcasts a discovery packet on every interface.
    pub id: Option<String>,
    /// The local address of the interface the camera is on. Unset: the one
    /// the kernel routes to `address`.
    pub interface_address: Option<String>,
    /// The camera's pixel format; all are converted to 8 bits.
    pub pixel_format: PixelFormatName,
    /// Mono12/Mono12Packed/Mono16 to 8 bits by `value >> shift`; default
    /// `bits - 8` (keeps the top 8 bits). Exclusive with `range`.
    pub shift: Option<u32>,
    /// Mono12/Mono12Packed/Mono16 to 8 bits by mapping `[lo, hi]` onto
    /// `[0, 255]`, for a backlight that uses only part of the range.
    pub range: Option<[u16; 2]>,
    /// GenICam `ExposureTime`, in µs. Unset: leave the camera's value.
    pub exposure_time_us: Option<f64>,
    /// GenICam `Gain` (dB on most cameras). Unset: leave the camera's value.
    pub gain: Option<f64>,
    /// GenICam `AcquisitionFrameRate`, in Hz (the bench runs ~9 at full frame).
    pub frame_rate_hz: Option<f64>,
    /// GenICam `Width` of the region of interest, pixels. Unset: the camera's.
    pub width: Option<u32>,
    /// GenICam `Height` of the region of interest, pixels.
    pub height: Option<u32>,
    /// GenICam `OffsetX`, pixels.
    pub offset_x: Option<u32>,
    /// GenICam `OffsetY`, pixels.
    pub offset_y: Option<u32>,
    /// GenICam `TriggerMode` (`"Off"` free-running, `"On"` triggered).
    pub trigger_mode: Option<String>,
    /// GenICam `TriggerSource` (e.g. `"Line1"`, `"Software"`).
    pub trigger_source: Option<String>,
    /// Any other GenICam feature, by its name, set after the ones above:
    /// integers, floats, booleans, or strings (enumeration entries).
    #[schemars(with = "BTreeMap<String, serde_json::Value>")]
    pub features: BTreeMap<String, toml::Value>,
    /// Receive with a packet socket (faster; needs CAP_NET_RAW). Must be off
    /// for a camera on the loopback interface.
    pub packet_socket: bool,
    /// Kernel receive buffer for the stream, bytes. Unset: two frames (one
    /// frame, Aravis' "auto", overflows when the receiving thread is late);
    /// the kernel caps it at `net.core.rmem_max`, so raise that to match.
    pub socket_buffer_bytes: Option<u32>,
    /// GVSP packet size, bytes (≤ MTU − 28). Unset: negotiated with the camera.
    pub packet_size: Option<u32>,
    /// Ask the camera to resend missing packets.
    pub packet_resend: bool,
    /// How long to wait for a missing packet before asking for it again, ms.
    pub packet_timeout_ms: u32,
    /// How long an incomplete frame is kept waiting for its packets, ms.
    pub frame_retention_ms: u32,
    /// Preallocated frame buffers given to the stream (a fixed pool).
    pub buffers: u32,
    /// No frame for this long while streaming means the camera is lost and
    /// the source reconnects, ms; 0 turns the watchdog off (a triggered
    /// camera may legitimately be silent).
    pub watchdog_ms: u32,
    /// The longest wait between reconnection attempts, ms (the wait doubles
    /// from a tenth of a second up to this).
    pub reconnect_max_ms: u32,
}

impl Default for GigeConfig {
    fn default() -> Self {
        GigeConfig {
            address: None,
            id: None,
            interface_address: None,
            pixel_format: PixelFormatName::Mono8,
            shift: None,
            range: None,
            exposure_time_us: None,
            gain: None,
            frame_rate_hz: None,
            width: None,
            height: None,
            offset_x: None,
            offset_y: None,
            trigger_mode: None,
            trigger_source: None,
            features: BTreeMap::new(),
            packet_socket: false,
            socket_buffer_bytes: None,
            packet_size: None,
            packet_resend: true,
            packet_timeout_ms: 20,
            frame_retention_ms: 200,
            buffers: 8,
            watchdog_ms: 3000,
            reconnect_max_ms: 2000,
        }
    }
}

impl GigeConfig {
    /// A configuration for the camera at `address`, everything else default.
    pub fn at_address(address: &str) -> Self {
        GigeConfig {
            address: Some(address.to_string()),
            ..GigeConfig::default()
        }
    }

    /// Checks every value; the error names the key (relative to `[source.gige]`).
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            self.address.is_some() || self.id.is_some(),
            "address",
            || "required: the camera's IP address (or `id`)".into(),
        )?;
        check(self.address.is_none() || self.id.is_none(), "id", || {
            "give either `address` or `id`, not both".into()
        })?;
        if let Some(a) = &self.address {
            ipv4_addr("address", a)?;
        }
        if let Some(id) = &self.id {
            check(!id.trim().is_empty(), "id", || "must not be empty".into())?;
        }
        if let Some(a) = &self.interface_address {
            ipv4_addr("interface_address", a)?;
        }
        let bits = self.pixel_format.bits();
        check(
            self.shift.is_none() || self.range.is_none(),
            "range",
            || "give either `shift` or `range`, not both".into(),
        )?;
        if let Some(s) = self.shift {
            check(s < bits, "shift", || {
                format!("{s} is more than {} for {bits}-bit pixels", bits - 1)
            })?;
        }
        if let Some([lo, hi]) = self.range {
            let max = (1u32 << bits) - 1;
            check(lo < hi && u32::from(hi) <= max, "range", || {
                format!("[{lo}, {hi}] must have lo < hi ≤ {max} for {bits}-bit pixels")
            })?;
        }
        for (key, v) in [
            ("exposure_time_us", self.exposure_time_us),
            ("frame_rate_hz", self.frame_rate_hz),
        ] {
            if let Some(v) = v {
                check(is_positive(v), key, || {
                    format!("{v} must be a positive number")
                })?;
            }
        }
        if let Some(g) = self.gain {
            check(g.is_finite(), "gain", || "must be a finite number".into())?;
        }
        for (key, v) in [("width", self.width), ("height", self.height)] {
            check(v != Some(0), key, || "must be at least 1".into())?;
        }
        for (key, v) in [
            ("trigger_mode", &self.trigger_mode),
            ("trigger_source", &self.trigger_source),
        ] {
            check(!matches!(v, Some(s) if s.trim().is_empty()), key, || {
                "must not be empty".into()
            })?;
        }
        for (name, value) in &self.features {
            let key = format!("features.{name}");
            check(
                !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                &key,
                || "not a GenICam feature name".into(),
            )?;
            let settable = match value {
                toml::Value::Integer(_) | toml::Value::Boolean(_) | toml::Value::String(_) => true,
                toml::Value::Float(f) => f.is_finite(),
                _ => false,
            };
            check(settable, &key, || {
                format!(
                    "a {} cannot be a feature value (integer, float, boolean or string)",
                    value.type_str()
                )
            })?;
        }
        if let Some(p) = self.packet_size {
            check((576..=65_000).contains(&p), "packet_size", || {
                format!("{p} is outside 576..=65000 bytes")
            })?;
        }
        if let Some(b) = self.socket_buffer_bytes {
            check(b >= 65_536, "socket_buffer_bytes", || {
                format!("{b} is below 65536 bytes")
            })?;
        }
        check((2..=64).contains(&self.buffers), "buffers", || {
            format!("{} is outside 2..=64", self.buffers)
        })?;
        for (key, v, lo) in [
            ("packet_timeout_ms", self.packet_timeout_ms, 1),
            ("frame_retention_ms", self.frame_retention_ms, 1),
            ("reconnect_max_ms", self.reconnect_max_ms, 100),
        ] {
            check((lo..=60_000).contains(&v), key, || {
                format!("{v} is outside {lo}..=60000 ms")
            })?;
        }
        super::watchdog::check_watchdog_ms(self.watchdog_ms)
    }

    /// How pixels deeper than 8 bits are reduced (`None` for Mono8).
    pub fn to_eight_bits(&self) -> Option<ToEightBits> {
        let bits = self.pixel_format.bits();
        if bits == 8 {
            return None;
        }
        Some(match (self.shift, self.range) {
            (_, Some([lo, hi])) => ToEightBits::Range { lo, hi },
            (Some(s), None) => ToEightBits::Shift(s),
            (None, None) => ToEightBits::Shift(bits - 8),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<GigeConfig, String> {
        let c: GigeConfig = toml::from_str(text).map_err(|e| e.to_string())?;
        c.validate().map_err(|e| e.to_string())?;
        Ok(c)
    }

    #[test]
    fn an_address_is_enough() {
        let c = parse("address = \"192.168.10.2\"").unwrap();
        assert_eq!(c, GigeConfig::at_address("192.168.10.2"));
        assert_eq!(c.to_eight_bits(), None);
    }

    #[test]
    fn mistakes_name_their_key() {
        for (text, key) in [
            ("", "address"),
            ("address = \"cam1\"", "address"),
            ("address = \"10.0.0.2\"\nid = \"x\"", "id"),
            (
                "address = \"10.0.0.2\"\npixel_format = \"Mono12\"\nshift = 12",
                "shift",
            ),
            (
                "address = \"10.0.0.2\"\npixel_format = \"Mono12\"\nrange = [100, 5000]",
                "range",
            ),
            ("address = \"10.0.0.2\"\nrange = [10, 5]", "range"),
            (
                "address = \"10.0.0.2\"\nexposure_time_us = -5.0",
                "exposure_time_us",
            ),
            ("address = \"10.0.0.2\"\nwidth = 0", "width"),
            ("address = \"10.0.0.2\"\nbuffers = 1", "buffers"),
            ("address = \"10.0.0.2\"\npacket_size = 100", "packet_size"),
            ("address = \"10.0.0.2\"\nwatchdog_ms = 50", "watchdog_ms"),
            (
                "address = \"10.0.0.2\"\n[features]\nGevSCPD = [1]",
                "features.GevSCPD",
            ),
            (
                "address = \"10.0.0.2\"\n[features]\n\"a b\" = 1",
                "features.a b",
            ),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.contains(&format!("`{key}`")), "{text:?}: {e}");
        }
        let e = parse("address = \"10.0.0.2\"\nbogus = 1").unwrap_err();
        assert!(e.contains("bogus"), "{e}");
        let e = parse("address = \"10.0.0.2\"\npixel_format = \"RGB8\"").unwrap_err();
        assert!(e.contains("RGB8") || e.contains("pixel_format"), "{e}");
    }

    #[test]
    fn deep_pixels_default_to_their_top_eight_bits() {
        let mut c = GigeConfig::at_address("10.0.0.2");
        c.pixel_format = PixelFormatName::Mono12Packed;
        assert_eq!(c.to_eight_bits(), Some(ToEightBits::Shift(4)));
        c.pixel_format = PixelFormatName::Mono16;
        assert_eq!(c.to_eight_bits(), Some(ToEightBits::Shift(8)));
        c.range = Some([100, 900]);
        assert_eq!(
            c.to_eight_bits(),
            Some(ToEightBits::Range { lo: 100, hi: 900 })
        );
    }
}
