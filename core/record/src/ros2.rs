//! ROS 2 bags: a depth image and its camera's intrinsics from an MCAP file
//! of `cdr`-encoded `sensor_msgs/msg/Image` and `sensor_msgs/msg/CameraInfo`
//! messages, the format robot labs record in (`ros2 bag record -s mcap`).
//!
//! The messages are decoded here, field by field, as the ROS 2 message
//! definitions lay them out in CDR (XCDR1, either byte order, each field
//! aligned to its size from the end of the 4-byte encapsulation header).
//! Depth images of encoding `16UC1` are millimetres, `32FC1` metres (0 or
//! NaN: no reading). The camera's distortion is not applied: give the
//! depth stream aligned and rectified (a RealSense's depth has none).

use std::collections::BTreeMap;
use std::path::Path;

use foldsformer_sim::Intrinsics;

use crate::capture::DepthImage;
use crate::error::RecordError;

/// The ROS 2 message types read here.
pub const IMAGE: &str = "sensor_msgs/msg/Image";
/// The camera info message.
pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";

/// A depth image from a bag, with the camera it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct BagCapture {
    /// The depth (m).
    pub depth: DepthImage,
    /// The intrinsics of the camera info message nearest it in time.
    pub intrinsics: Intrinsics,
    /// The depth topic read.
    pub depth_topic: String,
    /// The camera info topic read.
    pub info_topic: String,
    /// Its log time (ns).
    pub log_time_ns: u64,
    /// Whether the camera info's distortion coefficients are not all zero (not applied).
    pub distorted: bool,
}

/// A CDR reader over one message (after its encapsulation header).
struct Cdr<'a> {
    data: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> Cdr<'a> {
    fn new(message: &'a [u8]) -> Result<Self, String> {
        let little = match message.get(..2) {
            Some([0, 1]) => true,
            Some([0, 0]) => false,
            _ => {
                return Err("the message is not plain CDR (its encapsulation header is not 00 00 or 00 01)".into());
            }
        };
        Ok(Self { data: &message[4.min(message.len())..], at: 0, little })
    }

    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], String> {
        self.at = self.at.div_ceil(align) * align;
        let bytes = self.data.get(self.at..self.at + n).ok_or("the message ends early")?;
        self.at += n;
        Ok(bytes)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1, 1)?[0])
    }

    fn u32(&mut self) -> Result<u32, String> {
        let b: [u8; 4] = self.take(4, 4)?.try_into().map_err(|_| "the message ends early")?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    fn f64(&mut self) -> Result<f64, String> {
        let b: [u8; 8] = self.take(8, 8)?.try_into().map_err(|_| "the message ends early")?;
        Ok(if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        let b = self.take(n, 1)?;
        Ok(String::from_utf8_lossy(b.strip_suffix(&[0]).unwrap_or(b)).into_owned())
    }

    fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.u32()? as usize;
        self.take(n, 1)
    }

    fn f64s(&mut self, n: usize) -> Result<Vec<f64>, String> {
        (0..n).map(|_| self.f64()).collect()
    }

    /// `std_msgs/msg/Header`: the stamp and the frame id.
    fn header(&mut self) -> Result<(), String> {
        self.u32()?;
        self.u32()?;
        self.string()?;
        Ok(())
    }
}

/// `sensor_msgs/msg/Image` as depth (m).
fn decode_image(message: &[u8]) -> Result<DepthImage, String> {
    let mut c = Cdr::new(message)?;
    c.header()?;
    let (height, width) = (c.u32()?, c.u32()?);
    let encoding = c.string()?;
    let big = c.u8()? != 0;
    let step = c.u32()? as usize;
    let data = c.bytes()?;
    let bpp = match encoding.as_str() {
        "16UC1" | "mono16" => 2,
        "32FC1" => 4,
        other => {
            return Err(format!(
                "a depth image of encoding {other}; depth must be 16UC1 (millimetres) or 32FC1 (metres)"
            ));
        }
    };
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 || step < w * bpp || data.len() < step * (h - 1) + w * bpp {
        return Err(format!(
            "the image's {} bytes do not hold {w} x {h} pixels of {bpp} bytes (step {step})",
            data.len()
        ));
    }
    let mut depth_m = Vec::with_capacity(w * h);
    for v in 0..h {
        let row = &data[v * step..v * step + w * bpp];
        for px in row.chunks_exact(bpp) {
            let d = if bpp == 2 {
                let b = [px[0], px[1]];
                crate::capture::depth_of_units(if big { u16::from_be_bytes(b) } else { u16::from_le_bytes(b) }, 0.001)
            } else {
                let b = [px[0], px[1], px[2], px[3]];
                crate::capture::depth_of_metres(if big { f32::from_be_bytes(b) } else { f32::from_le_bytes(b) })
            };
            depth_m.push(d);
        }
    }
    Ok(DepthImage { width_px: width, height_px: height, depth_m })
}

/// `sensor_msgs/msg/CameraInfo`: the intrinsics of K, and whether D is non-zero.
fn decode_camera_info(message: &[u8]) -> Result<(Intrinsics, bool), String> {
    let mut c = Cdr::new(message)?;
    c.header()?;
    let (height, width) = (c.u32()?, c.u32()?);
    c.string()?;
    let nd = c.u32()? as usize;
    let d = c.f64s(nd)?;
    let k = c.f64s(9)?;
    let intrinsics = Intrinsics { width_px: width, height_px: height, fx: k[0], fy: k[4], cx: k[2], cy: k[5] };
    intrinsics.check().map_err(|e| format!("its K matrix is not a camera's: {e}"))?;
    Ok((intrinsics, d.iter().any(|&x| x != 0.0)))
}

/// The depth message `index` (0-based, in log time order) of `depth_topic`
/// and the camera info of `info_topic` nearest it in time; each topic may be
/// left out where the bag has only one of its type.
pub fn read_depth_bag(
    path: &Path,
    depth_topic: Option<&str>,
    info_topic: Option<&str>,
    index: usize,
) -> Result<BagCapture, RecordError> {
    let bytes = std::fs::read(path).map_err(RecordError::io(path))?;
    let bad = |why: String| RecordError::invalid(path, why);
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| bad(format!("not a readable MCAP file ({e})")))?
        .ok_or_else(|| bad("the MCAP file has no summary: let the recorder finish the bag".into()))?;
    let mut by_type: BTreeMap<&str, Vec<(String, u16)>> = BTreeMap::new();
    let mut listing = Vec::new();
    for ch in summary.channels.values() {
        let ty = ch.schema.as_ref().map_or("", |s| s.name.as_str());
        listing.push(format!("{} ({ty}, {})", ch.topic, ch.message_encoding));
        if ch.message_encoding == "cdr" && (ty == IMAGE || ty == CAMERA_INFO) {
            by_type.entry(if ty == IMAGE { IMAGE } else { CAMERA_INFO }).or_default().push((ch.topic.clone(), ch.id));
        }
    }
    let choose = |ty: &str, given: Option<&str>, flag: &str| -> Result<(String, u16), RecordError> {
        let found = by_type.get(ty).cloned().unwrap_or_default();
        match given {
            Some(t) => found
                .iter()
                .find(|(name, _)| name == t)
                .cloned()
                .ok_or_else(|| bad(format!("no {ty} topic {t} in the bag; its topics: {}", listing.join(", ")))),
            None => match found.as_slice() {
                [one] => Ok(one.clone()),
                [] => Err(bad(format!("the bag has no cdr {ty} topic; its topics: {}", listing.join(", ")))),
                many => Err(bad(format!(
                    "the bag has {} {ty} topics ({}): choose one with {flag}",
                    many.len(),
                    many.iter().map(|(t, _)| t.as_str()).collect::<Vec<_>>().join(", ")
                ))),
            },
        }
    };
    let (depth_topic, depth_id) = choose(IMAGE, depth_topic, "--depth-topic")?;
    let (info_topic, info_id) = choose(CAMERA_INFO, info_topic, "--info-topic")?;
    // First the depth messages' times (not their bytes: a bag holds many), then the one chosen.
    let stream = || mcap::MessageStream::new(&bytes).map_err(|e| bad(format!("not a readable MCAP file ({e})")));
    let mut times = Vec::new();
    let mut infos = Vec::new();
    for (k, m) in stream()?.enumerate() {
        let m = m.map_err(|e| bad(format!("the bag breaks off ({e})")))?;
        if m.channel.id == depth_id {
            times.push((m.log_time, k));
        } else if m.channel.id == info_id {
            infos.push((m.log_time, m.data.into_owned()));
        }
    }
    times.sort();
    let count = times.len();
    let (t, at) = *times.get(index).ok_or_else(|| {
        bad(format!("--bag-index {index}: {depth_topic} has {count} messages (0 to {})", count.saturating_sub(1)))
    })?;
    let data = stream()?
        .nth(at)
        .ok_or_else(|| bad("the bag changed while it was read".into()))?
        .map_err(|e| bad(format!("the bag breaks off ({e})")))?
        .data;
    let depth = decode_image(&data).map_err(|why| bad(format!("{depth_topic} message {index}: {why}")))?;
    let (_, info) = infos
        .iter()
        .min_by_key(|(ti, _)| ti.abs_diff(t))
        .ok_or_else(|| bad(format!("{info_topic} has no messages")))?;
    let (intrinsics, distorted) = decode_camera_info(info).map_err(|why| bad(format!("{info_topic}: {why}")))?;
    if (intrinsics.width_px, intrinsics.height_px) != (depth.width_px, depth.height_px) {
        return Err(bad(format!(
            "{info_topic} describes {} x {} images, {depth_topic} holds {} x {}: record the camera info of the \
             depth stream (aligned_depth_to_color's with its own)",
            intrinsics.width_px, intrinsics.height_px, depth.width_px, depth.height_px
        )));
    }
    Ok(BagCapture { depth, intrinsics, depth_topic, info_topic, log_time_ns: t, distorted })
}
