//! Unit newtypes for the quantities that are easy to mix up.
//!
//! Everything inside the crate is SI: metres, diopters (m⁻¹) and seconds. Millimetres and
//! micrometres appear only at the edges (config keys, printing), converted once.

use serde::{Deserialize, Serialize};
use std::fmt;

macro_rules! unit {
    ($(#[$doc:meta])* $name:ident, $sym:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub f64);

        impl $name {
            /// The raw SI value.
            #[inline]
            pub const fn get(self) -> f64 {
                self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                match f.precision() {
                    Some(p) => write!(f, "{:.*} {}", p, self.0, $sym),
                    None => write!(f, "{} {}", self.0, $sym),
                }
            }
        }
    };
}

unit!(
    /// A length in metres. Depths are z along the optical axis, measured from the main lens.
    Meters,
    "m"
);
unit!(
    /// An optical power or vergence in diopters (m⁻¹).
    Diopters,
    "m⁻¹"
);
unit!(
    /// A time in seconds. t = 0 is the moment the LC lens is told to switch.
    Seconds,
    "s"
);

impl Meters {
    /// From millimetres.
    #[inline]
    pub fn from_mm(mm: f64) -> Self {
        Self(mm * 1e-3)
    }
    /// From micrometres.
    #[inline]
    pub fn from_um(um: f64) -> Self {
        Self(um * 1e-6)
    }
    /// In millimetres.
    #[inline]
    pub fn mm(self) -> f64 {
        self.0 * 1e3
    }
    /// In micrometres.
    #[inline]
    pub fn um(self) -> f64 {
        self.0 * 1e6
    }
    /// In centimetres.
    #[inline]
    pub fn cm(self) -> f64 {
        self.0 * 1e2
    }
    /// The vergence 1/self. A distance of +∞ is 0 m⁻¹.
    #[inline]
    pub fn recip(self) -> Diopters {
        Diopters(1.0 / self.0)
    }
}

impl Diopters {
    /// The distance 1/self (0 m⁻¹ is +∞ m).
    #[inline]
    pub fn recip(self) -> Meters {
        Meters(1.0 / self.0)
    }
}

impl Seconds {
    /// From milliseconds.
    #[inline]
    pub fn from_ms(ms: f64) -> Self {
        Self(ms * 1e-3)
    }
    /// From microseconds.
    #[inline]
    pub fn from_us(us: f64) -> Self {
        Self(us * 1e-6)
    }
}
