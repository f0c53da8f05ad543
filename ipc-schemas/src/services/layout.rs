//! The memory layout of a payload, as peers in other languages must mirror
//! it: size, alignment and every field's offset and size.

use serde::Serialize;

/// One field of a payload.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FieldLayout {
    /// The field's name.
    pub name: &'static str,
    /// Its offset in bytes.
    pub offset: usize,
    /// Its size in bytes.
    pub size: usize,
}

/// One payload's layout.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PayloadLayout {
    /// The iceoryx2 type name.
    pub type_name: &'static str,
    /// Size in bytes.
    pub size: usize,
    /// Alignment in bytes.
    pub align: usize,
    /// The fields in declaration order.
    pub fields: Vec<FieldLayout>,
}

/// The layout of the `#[repr(C)]` struct `$ty` with fields `$field...`.
#[macro_export]
macro_rules! payload_layout {
    ($ty:ty { $($field:ident),* $(,)? }) => {{
        fn size_of_field<T>(_: impl Fn(&$ty) -> &T) -> usize {
            core::mem::size_of::<T>()
        }
        $crate::services::layout::PayloadLayout {
            // SAFETY: `type_name` has no preconditions; it is only `unsafe`
            // so that implementors promise a unique name.
            type_name: unsafe { <$ty as iceoryx2::prelude::ZeroCopySend>::type_name() },
            size: core::mem::size_of::<$ty>(),
            align: core::mem::align_of::<$ty>(),
            fields: vec![$($crate::services::layout::FieldLayout {
                name: stringify!($field),
                offset: core::mem::offset_of!($ty, $field),
                size: size_of_field(|v: &$ty| &v.$field),
            }),*],
        }
    }};
}

/// The layouts of every header the services carry.
pub fn all() -> Vec<PayloadLayout> {
    use super::particles::ParticleFrameHeader;
    use super::plugin::{PluginRequestHeader, PluginResponseHeader};
    use super::policy::{PolicyRequestHeader, PolicyResponseHeader};
    vec![
        payload_layout!(PolicyRequestHeader {
            episode,
            frame,
            sim_time,
            state,
            image_width,
            image_height,
            camera_count,
            task_len,
            task,
            keypoint_count,
        }),
        payload_layout!(PolicyResponseHeader {
            status,
            horizon,
            action_dim,
            message_len,
            message,
        }),
        payload_layout!(ParticleFrameHeader {
            job,
            frame,
            sim_time,
            particle_count,
        }),
        payload_layout!(PluginRequestHeader {
            kind,
            params_len,
            job,
            index,
            seed,
            particles,
            frames,
            grasp,
            table_height,
        }),
        payload_layout!(PluginResponseHeader {
            status,
            kind,
            count,
            instance,
            plugin_kind,
            name_len,
            version_len,
            message_len,
            name,
            version,
            message,
        }),
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn fields_tile_each_header_without_gaps() {
        for layout in super::all() {
            let mut end = 0;
            for f in &layout.fields {
                assert_eq!(f.offset, end, "{} {}", layout.type_name, f.name);
                end = f.offset + f.size;
            }
            assert_eq!(end, layout.size, "{}", layout.type_name);
        }
    }
}
