//! The page's encodings, shared by the scene and the frames: float
//! arrays as base64 of little-endian f32, rotations as quaternions.

use base64::Engine as _;
use nalgebra::UnitQuaternion;

use delayref::spatial::Se3;

/// base64 of `values` as little-endian f32.
pub(super) fn floats(values: impl IntoIterator<Item = f64>) -> String {
    let bytes: Vec<u8> = values
        .into_iter()
        .flat_map(|v| (v as f32).to_le_bytes())
        .collect();
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// `(x, y, z, w)` of a rotation matrix.
pub(super) fn quaternion(pose: &Se3) -> [f64; 4] {
    let q = UnitQuaternion::from_matrix(&pose.rotation);
    [q.i, q.j, q.k, q.w]
}
