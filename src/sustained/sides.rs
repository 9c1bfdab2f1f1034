//! Names for the sides of a sustained run: the shaft's two guide strings, the skip's two
//! slipper plates and the four faces a plate turns to a guide.
//!
//! A leaf module (it uses nothing of the crate), so that the request, the shaft, the run
//! and the result documents can all name a guide without depending on each other.

/// One of the two guide strings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub enum Guide {
    /// Guide A, on the skip's `+y` side (the first impact's guide).
    A,
    /// Guide B, on the `−y` side.
    B,
}

impl Guide {
    /// `"A"` or `"B"`.
    pub fn name(self) -> &'static str {
        match self {
            Guide::A => "A",
            Guide::B => "B",
        }
    }
}

/// One of the slipper plates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Plate {
    /// `l_1` above the centre of gravity.
    Top,
    /// `l_2` below it (rigid skip only).
    Bottom,
}

impl Plate {
    /// `"top"` or `"bottom"`.
    pub fn name(self) -> &'static str {
        match self {
            Plate::Top => "top",
            Plate::Bottom => "bottom",
        }
    }

    /// Index into the state arrays.
    pub fn index(self) -> usize {
        match self {
            Plate::Top => 0,
            Plate::Bottom => 1,
        }
    }
}

/// A plate face towards a guide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Face {
    /// The plate.
    pub plate: Plate,
    /// The guide it faces.
    pub guide: Guide,
}

/// The four faces, in index order (`plate·2 + guide`).
pub const FACES: [Face; 4] = [
    Face { plate: Plate::Top, guide: Guide::A },
    Face { plate: Plate::Top, guide: Guide::B },
    Face { plate: Plate::Bottom, guide: Guide::A },
    Face { plate: Plate::Bottom, guide: Guide::B },
];

impl Face {
    /// Index into [`FACES`].
    pub fn index(self) -> usize {
        2 * self.plate.index() + usize::from(self.guide == Guide::B)
    }
}
