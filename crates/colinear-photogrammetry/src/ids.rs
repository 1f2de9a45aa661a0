//! Ids of cameras, photos and object points: strings in files, newtypes
//! inside so that a photo id cannot be passed where a point id is meant.

use std::fmt;

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub String);

        impl $name {
            /// The id as written in the input.
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }

        // Lookups by `&str` (no String built per lookup): String and str
        // hash and compare alike.
        impl std::borrow::Borrow<str> for $name {
            fn borrow(&self) -> &str {
                &self.0
            }
        }

        impl From<&str> for $name {
            fn from(s: &str) -> Self {
                $name(s.to_string())
            }
        }
    };
}

id_type!(
    /// Id of a camera (one interior orientation shared by its photos).
    CameraId
);
id_type!(
    /// Id of a photo (one exterior orientation).
    PhotoId
);
id_type!(
    /// Id of an object point (control, check or tie point).
    PointId
);
