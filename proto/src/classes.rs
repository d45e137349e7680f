//! Object classes of interest. The list lives here, once, for every crate.

use serde::{Deserialize, Serialize};

/// Index of a detected object's class. The well-known classes of interest are the constants below; other
/// values are allowed (a user's model may have more classes, and the in-process test bed gives every object
/// its own class so that de-duplication is exact there).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ClassId(pub u16);

impl ClassId {
    pub const CAR: ClassId = ClassId(0);
    /// Trucks and buses: one class, as in the paper's "cars" group.
    pub const TRUCK: ClassId = ClassId(1);
    pub const PERSON: ClassId = ClassId(2);

    /// The classes of interest, in index order.
    pub const OF_INTEREST: [ClassId; 3] = [Self::CAR, Self::TRUCK, Self::PERSON];

    /// Human-readable name of a well-known class, `None` for others.
    pub fn name(self) -> Option<&'static str> {
        match self {
            Self::CAR => Some("car"),
            Self::TRUCK => Some("truck"),
            Self::PERSON => Some("person"),
            _ => None,
        }
    }

    /// Parses a well-known class name.
    pub fn from_name(name: &str) -> Option<ClassId> {
        Self::OF_INTEREST.into_iter().find(|c| c.name() == Some(name))
    }

    /// The class of interest that a detector's label stands for: this project's names, and the COCO names a
    /// stock YOLO model uses (`bus` counts as a truck; `pedestrian` as a person). Case-insensitive.
    pub fn from_model_label(label: &str) -> Option<ClassId> {
        match label.trim().to_ascii_lowercase().as_str() {
            "car" => Some(Self::CAR),
            "truck" | "bus" => Some(Self::TRUCK),
            "person" | "pedestrian" => Some(Self::PERSON),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for c in ClassId::OF_INTEREST {
            assert_eq!(ClassId::from_name(c.name().unwrap()), Some(c));
        }
        assert_eq!(ClassId::from_name("carrot"), None);
        assert_eq!(ClassId(77).name(), None);
        assert_eq!(ClassId::from_model_label("Bus"), Some(ClassId::TRUCK));
        assert_eq!(ClassId::from_model_label("kite"), None);
    }
}
