//! H.264 video: frames encoded by openh264 (every frame kept, a key frame
//! every second), stored as Annex-B samples, and muxed into MP4 files at a
//! constant frame rate, one sample per frame, with the parameter sets kept
//! in band so episodes encoded apart play as one stream.

use std::io::{Read, Write};
use std::path::Path;

use openh264::OpenH264API;
use openh264::encoder::{
    BitRate, Encoder, EncoderConfig, FrameRate, IntraFramePeriod, RateControlMode,
};
use openh264::formats::{RgbSliceU8, YUVBuffer};
use thiserror::Error;

use crate::render::raster::Image;

/// Ticks per frame in the MP4 time scale.
const TICKS_PER_FRAME: u32 = 512;
const NAL_IDR: u8 = 5;
const NAL_SPS: u8 = 7;
const NAL_PPS: u8 = 8;

/// Why video could not be encoded or written.
#[derive(Debug, Error)]
pub enum VideoError {
    /// The encoder refused its settings or a frame.
    #[error("H.264 encoder: {0}")]
    Encoder(String),
    /// A frame's size differs from the stream's.
    #[error("frame of {got:?} pixels in a {want:?} video")]
    Size {
        /// The frame's (width, height).
        got: (usize, usize),
        /// The stream's.
        want: (usize, usize),
    },
    /// A frame's bytes are not a frame of the stream's size.
    #[error("a frame of {got} bytes in a {want:?} video (width x height x 3 bytes a frame)")]
    Bytes {
        /// The frame's bytes.
        got: usize,
        /// The stream's (width, height).
        want: (usize, usize),
    },
    /// The decoder could not be made or refused a frame.
    #[error("H.264 decoder: {0}")]
    Decoder(String),
    /// The stream has no parameter sets in its first frame.
    #[error("the first frame of {0} has no SPS and PPS; was it encoded by this tool?")]
    NoParameterSets(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MP4 file could not be written (the muxer's message is in the I/O error).
    #[error(transparent)]
    Write(#[from] crate::io::atomic::WriteError),
    /// An MP4 file could not be read or decoded.
    #[error("{path}: {reason}")]
    Decode {
        /// The file.
        path: String,
        /// What was wrong.
        reason: String,
    },
}

/// One encoded frame: Annex-B NAL units.
pub type Sample = Vec<u8>;

/// Encodes frames of one size into H.264 samples.
pub struct VideoEncoder {
    encoder: Encoder,
    size: (usize, usize),
}

impl VideoEncoder {
    /// An encoder for `size` (width, height) frames at `fps`.
    pub fn new(size: (usize, usize), fps: u32) -> Result<Self, VideoError> {
        let pixels = (size.0 * size.1) as f32;
        // About 0.2 bits per pixel per frame: little visible loss on rendered scenes.
        let bitrate = (pixels * fps as f32 * 0.2) as u32;
        let config = EncoderConfig::new()
            .bitrate(BitRate::from_bps(bitrate))
            .max_frame_rate(FrameRate::from_hz(fps as f32))
            .rate_control_mode(RateControlMode::Off)
            .skip_frames(false)
            .intra_frame_period(IntraFramePeriod::from_num_frames(fps))
            .num_threads(1);
        let encoder = Encoder::with_api_config(OpenH264API::from_source(), config)
            .map_err(|e| VideoError::Encoder(e.to_string()))?;
        Ok(Self { encoder, size })
    }

    /// The next frame's sample.
    pub fn encode(&mut self, image: &Image) -> Result<Sample, VideoError> {
        if (image.width, image.height) != self.size {
            return Err(VideoError::Size {
                got: (image.width, image.height),
                want: self.size,
            });
        }
        self.encode_rgb(&image.rgb)
    }

    /// The next frame's sample, from its RGB bytes (row after row, of the
    /// stream's size).
    fn encode_rgb(&mut self, rgb: &[u8]) -> Result<Sample, VideoError> {
        let (width, height) = self.size;
        if rgb.len() != width * height * 3 {
            return Err(VideoError::Bytes {
                got: rgb.len(),
                want: self.size,
            });
        }
        let yuv = YUVBuffer::from_rgb8_source(RgbSliceU8::new(rgb, self.size));
        let stream = self
            .encoder
            .encode(&yuv)
            .map_err(|e| VideoError::Encoder(e.to_string()))?;
        let sample = stream.to_vec();
        if sample.is_empty() {
            return Err(VideoError::Encoder("a frame was skipped".into()));
        }
        Ok(sample)
    }
}

/// One camera's frames passed through the H.264 encoder that `generate`
/// films with and the decoder that `train` reads the videos with, frame by
/// frame: a policy trained on the videos is then shown what it learned from,
/// not the sharper rendered frames.
pub struct VideoRoundTrip {
    encoder: VideoEncoder,
    decoder: openh264::decoder::Decoder,
}

impl VideoRoundTrip {
    /// A round trip of `size` (width, height) frames at `fps`, starting a
    /// stream as an episode's video does.
    pub fn new(size: (usize, usize), fps: u32) -> Result<Self, VideoError> {
        let decoder =
            openh264::decoder::Decoder::new().map_err(|e| VideoError::Decoder(e.to_string()))?;
        Ok(Self {
            encoder: VideoEncoder::new(size, fps)?,
            decoder,
        })
    }

    /// Replaces the frame `rgb` (row after row, of the stream's size) by
    /// its decoded self.
    pub fn pass(&mut self, rgb: &mut [u8]) -> Result<(), VideoError> {
        let sample = self.encoder.encode_rgb(rgb)?;
        let decoded = self
            .decoder
            .decode(&sample)
            .map_err(|e| VideoError::Decoder(e.to_string()))?
            .ok_or_else(|| VideoError::Decoder("it held a frame back".into()))?;
        decoded.write_rgb8(rgb);
        Ok(())
    }
}

/// The NAL units of an Annex-B sample, without start codes.
pub fn nal_units(sample: &[u8]) -> Vec<&[u8]> {
    let mut starts = Vec::new();
    let mut i = 0;
    while i + 3 <= sample.len() {
        if sample[i] == 0 && sample[i + 1] == 0 && sample[i + 2] == 1 {
            starts.push(i + 3);
            i += 3;
        } else {
            i += 1;
        }
    }
    let mut units = Vec::with_capacity(starts.len());
    for (k, &start) in starts.iter().enumerate() {
        let mut end = starts.get(k + 1).map_or(sample.len(), |&next| next - 3);
        // A four-byte start code leaves one zero before the next three.
        while end > start && k + 1 < starts.len() && sample[end - 1] == 0 {
            end -= 1;
        }
        units.push(&sample[start..end]);
    }
    units
}

fn nal_type(unit: &[u8]) -> u8 {
    unit.first().map_or(0, |b| b & 0x1f)
}

/// Whether `sample` holds a key (IDR) frame.
pub fn is_key_frame(sample: &[u8]) -> bool {
    nal_units(sample).iter().any(|u| nal_type(u) == NAL_IDR)
}

/// Appends `samples` to a sample file (each: a little-endian u32 length, then the bytes).
pub fn write_samples(w: &mut impl Write, samples: &[Sample]) -> std::io::Result<()> {
    for s in samples {
        w.write_all(&(s.len() as u32).to_le_bytes())?;
        w.write_all(s)?;
    }
    Ok(())
}

/// Reads a sample file written by [`write_samples`].
pub fn read_samples(path: &Path) -> Result<Vec<Sample>, VideoError> {
    let io = |source| VideoError::Io {
        path: path.display().to_string(),
        source,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(io)?;
    let mut samples = Vec::new();
    let mut rest = bytes.as_slice();
    while !rest.is_empty() {
        let (len, tail) = rest.split_at_checked(4).ok_or_else(|| {
            io(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "truncated sample length",
            ))
        })?;
        let len = u32::from_le_bytes(len.try_into().expect("four bytes")) as usize;
        let (sample, tail) = tail.split_at_checked(len).ok_or_else(|| {
            io(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "truncated sample",
            ))
        })?;
        samples.push(sample.to_vec());
        rest = tail;
    }
    Ok(samples)
}

/// Writes `samples` (frames in order, the first a key frame) as an MP4 file
/// of `size` at `fps`, every frame lasting the same time.
pub fn write_mp4<'a>(
    path: &Path,
    size: (usize, usize),
    fps: u32,
    samples: impl IntoIterator<Item = &'a Sample>,
) -> Result<(), VideoError> {
    let name = path.display().to_string();
    let mut samples = samples.into_iter().peekable();
    let first = samples
        .peek()
        .ok_or_else(|| VideoError::NoParameterSets(name.clone()))?;
    let units = nal_units(first);
    let find = |kind| {
        units
            .iter()
            .find(|u| nal_type(u) == kind)
            .map(|u| u.to_vec())
    };
    let (Some(sps), Some(pps)) = (find(NAL_SPS), find(NAL_PPS)) else {
        return Err(VideoError::NoParameterSets(name));
    };
    crate::io::atomic::write_atomically(path, |w| {
        let config = mp4::Mp4Config {
            major_brand: "isom".parse().expect("a four-character code"),
            minor_version: 512,
            compatible_brands: ["isom", "iso2", "avc1", "mp41"]
                .map(|b| b.parse().expect("a four-character code"))
                .to_vec(),
            timescale: fps * TICKS_PER_FRAME,
        };
        let to_io = |e: mp4::Error| std::io::Error::other(e.to_string());
        let mut writer = mp4::Mp4Writer::write_start(w, &config).map_err(to_io)?;
        writer
            .add_track(&mp4::TrackConfig {
                track_type: mp4::TrackType::Video,
                timescale: fps * TICKS_PER_FRAME,
                language: "und".into(),
                media_conf: mp4::MediaConfig::AvcConfig(mp4::AvcConfig {
                    width: size.0 as u16,
                    height: size.1 as u16,
                    seq_param_set: sps,
                    pic_param_set: pps,
                }),
            })
            .map_err(to_io)?;
        for (frame, sample) in samples.enumerate() {
            let mut avcc = Vec::with_capacity(sample.len() + 8);
            let mut key = false;
            for unit in nal_units(sample) {
                key |= nal_type(unit) == NAL_IDR;
                avcc.extend_from_slice(&(unit.len() as u32).to_be_bytes());
                avcc.extend_from_slice(unit);
            }
            writer
                .write_sample(
                    1,
                    &mp4::Mp4Sample {
                        start_time: frame as u64 * TICKS_PER_FRAME as u64,
                        duration: TICKS_PER_FRAME,
                        rendering_offset: 0,
                        is_sync: key,
                        bytes: bytes::Bytes::from(avcc),
                    },
                )
                .map_err(to_io)?;
        }
        writer.write_end().map_err(to_io)?;
        Ok(())
    })
    .map_err(VideoError::from)
}

/// Decodes the H.264 video track of the MP4 file `path` frame by frame,
/// handing each frame's size and RGB bytes (row after row) to `on_frame`;
/// returns the frames decoded.
pub fn decode_mp4(
    path: &Path,
    mut on_frame: impl FnMut((usize, usize), &[u8]),
) -> Result<usize, VideoError> {
    let fail = |reason: String| VideoError::Decode {
        path: path.display().to_string(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|source| VideoError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let mut reader = mp4::Mp4Reader::read_header(std::io::BufReader::new(file), size)
        .map_err(|e| fail(e.to_string()))?;
    let (track, parameter_sets) = {
        let (id, track) = reader
            .tracks()
            .iter()
            .find(|(_, t)| matches!(t.track_type(), Ok(mp4::TrackType::Video)))
            .ok_or_else(|| fail("no video track".into()))?;
        match track.media_type() {
            Ok(mp4::MediaType::H264) => {}
            other => {
                return Err(fail(format!(
                    "the video is {}, not H.264: only H.264 videos (as `deformgen generate` writes them) are decoded",
                    other.map_or_else(|e| e.to_string(), |m| m.to_string())
                )));
            }
        }
        // Streams that keep their parameter sets out of band get them first.
        let mut sets = Vec::new();
        for unit in [
            track.sequence_parameter_set(),
            track.picture_parameter_set(),
        ]
        .into_iter()
        .flatten()
        {
            sets.extend_from_slice(&[0, 0, 0, 1]);
            sets.extend_from_slice(unit);
        }
        (*id, sets)
    };
    let count = reader
        .sample_count(track)
        .map_err(|e| fail(e.to_string()))?;
    let mut decoder = openh264::decoder::Decoder::new().map_err(|e| fail(e.to_string()))?;
    let mut rgb = Vec::new();
    let mut frames = 0;
    let mut deliver = |yuv: &openh264::decoder::DecodedYUV| {
        use openh264::formats::YUVSource as _;
        let dimensions = yuv.dimensions();
        rgb.resize(dimensions.0 * dimensions.1 * 3, 0);
        yuv.write_rgb8(&mut rgb);
        on_frame(dimensions, &rgb);
        frames += 1;
    };
    let mut packet = parameter_sets;
    for id in 1..=count {
        let sample = reader
            .read_sample(track, id)
            .map_err(|e| fail(e.to_string()))?
            .ok_or_else(|| fail(format!("sample {id} of {count} is missing")))?;
        let mut rest = &sample.bytes[..];
        while let Some((length, tail)) = rest.split_first_chunk::<4>() {
            let length = u32::from_be_bytes(*length) as usize;
            let unit = tail
                .get(..length)
                .ok_or_else(|| fail(format!("sample {id}: a NAL unit runs past its end")))?;
            packet.extend_from_slice(&[0, 0, 0, 1]);
            packet.extend_from_slice(unit);
            rest = &tail[length..];
        }
        let decoded = decoder
            .decode(&packet)
            .map_err(|e| fail(format!("sample {id}: {e}")))?;
        if let Some(yuv) = decoded {
            deliver(&yuv);
        }
        packet.clear();
    }
    for yuv in decoder.flush_remaining().map_err(|e| fail(e.to_string()))? {
        deliver(&yuv);
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annex_b_units_split_on_three_and_four_byte_start_codes() {
        let sample = [
            0, 0, 0, 1, 0x67, 1, 2, 0, 0, 1, 0x68, 3, 0, 0, 0, 1, 0x65, 4, 5,
        ];
        let units = nal_units(&sample);
        assert_eq!(
            units,
            vec![&[0x67, 1, 2][..], &[0x68, 3][..], &[0x65, 4, 5][..]]
        );
        assert!(is_key_frame(&sample));
    }

    #[test]
    fn every_frame_is_kept_and_the_first_is_a_key_frame() {
        let mut encoder = VideoEncoder::new((64, 48), 30).expect("encoder");
        let mut samples = Vec::new();
        for k in 0..10u8 {
            let image = Image {
                width: 64,
                height: 48,
                rgb: vec![k * 20; 64 * 48 * 3],
                depth: None,
            };
            samples.push(encoder.encode(&image).expect("frame"));
        }
        assert_eq!(samples.len(), 10);
        assert!(is_key_frame(&samples[0]));
        let dir = tempfile::tempdir().expect("a folder");
        let path = dir.path().join("ten.mp4");
        write_mp4(&path, (64, 48), 30, samples.iter()).expect("written");
        let mut greys = Vec::new();
        let decoded = decode_mp4(&path, |size, rgb| {
            assert_eq!(size, (64, 48));
            greys.push(rgb.iter().map(|&v| v as f64).sum::<f64>() / rgb.len() as f64);
        })
        .expect("decoded");
        assert_eq!(decoded, 10, "every frame comes back");
        for (k, grey) in greys.iter().enumerate() {
            assert!((grey - k as f64 * 20.0).abs() < 4.0, "frame {k}: {grey}");
        }
        let wrong = Image {
            width: 32,
            height: 48,
            rgb: vec![0; 32 * 48 * 3],
            depth: None,
        };
        assert!(matches!(
            encoder.encode(&wrong),
            Err(VideoError::Size { .. })
        ));
    }

    /// 96 x 56 RGB frames of a moving pattern with sharp edges.
    fn moving_pattern(frames: usize) -> Vec<Vec<u8>> {
        let (w, h) = (96, 56);
        (0..frames)
            .map(|k| {
                let mut rgb = vec![0u8; w * h * 3];
                for y in 0..h {
                    for x in 0..w {
                        let on = (x + 2 * k) % 13 < 3 || (y * 7 + x) % 29 == 0;
                        let pixel = &mut rgb[(y * w + x) * 3..][..3];
                        pixel.copy_from_slice(&if on { [40, 30, 200] } else { [180, 170, 150] });
                    }
                }
                rgb
            })
            .collect()
    }

    #[test]
    fn the_round_trip_shows_each_frame_as_the_written_video_decodes_it() {
        let frames = moving_pattern(40);
        let mut trip = VideoRoundTrip::new((96, 56), 30).expect("round trip");
        let mut passed = Vec::new();
        for frame in &frames {
            let mut rgb = frame.clone();
            trip.pass(&mut rgb).expect("passed");
            passed.push(rgb);
        }
        let mut encoder = VideoEncoder::new((96, 56), 30).expect("encoder");
        let samples: Vec<Sample> = frames
            .iter()
            .map(|rgb| encoder.encode_rgb(rgb).expect("frame"))
            .collect();
        let dir = tempfile::tempdir().expect("a folder");
        let path = dir.path().join("pattern.mp4");
        write_mp4(&path, (96, 56), 30, samples.iter()).expect("written");
        let mut read = Vec::new();
        decode_mp4(&path, |_, rgb| read.push(rgb.to_vec())).expect("decoded");
        assert_eq!(read.len(), frames.len());
        for (k, (seen, stored)) in passed.iter().zip(&read).enumerate() {
            assert!(seen == stored, "frame {k} differs from the video's");
        }
        // The codec changes the frames: what the round trip is for.
        let changed = frames
            .iter()
            .zip(&passed)
            .flat_map(|(a, b)| a.iter().zip(b))
            .filter(|(a, b)| a.abs_diff(**b) > 8)
            .count();
        assert!(changed > 0, "no pixel changed by more than 8");
        let mut short = vec![0u8; 10];
        assert!(matches!(
            trip.pass(&mut short),
            Err(VideoError::Bytes { got: 10, .. })
        ));
    }
}
