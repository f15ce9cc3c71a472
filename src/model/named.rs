//! Enums whose values have fixed snake-case names: the settings choices (the sampler's `method`,
//! the planner's `regrasp`, ...) and outcome kinds (planner failures). One macro gives each the
//! serde names, `FromStr` (its error lists the valid names), `Display` and the list of names, so
//! that a command line can offer and parse them without the library depending on clap.
//! Written by hand: the few lines of `macro_rules!` replace a derive crate (strum) the project
//! does not otherwise need.

/// A name that is none of an enum's values.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{value}` is not a valid {what}; expected one of: {}", .expected.join(", "))]
pub struct UnknownName {
    /// What the enum chooses (e.g. `sampler method`).
    pub what: &'static str,
    /// The name given.
    pub value: String,
    /// The valid names.
    pub expected: &'static [&'static str],
}

/// Declares an enum whose every variant has a name (`Variant = "name"`): derives `Clone`, `Copy`,
/// `Debug`, `Eq`, `Ord`, `Hash` and serde (by those names), and implements `as_str`, `ALL`,
/// `NAMES`, `Display` and `FromStr` (error [`UnknownName`]). The string in parentheses after the
/// enum's name says what it chooses, for error messages.
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident ($what:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(
            Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
        )]
        $vis enum $name {
            $( $(#[$vmeta])* #[serde(rename = $text)] $variant, )+
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// The name of every value, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($text),+];

            /// This value's name, as written in task files, flags and JSON.
            pub fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::model::UnknownName;

            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s {
                    $($text => Ok($name::$variant),)+
                    _ => Err($crate::model::UnknownName {
                        what: $what,
                        value: s.to_string(),
                        expected: Self::NAMES,
                    }),
                }
            }
        }
    };
}

pub(crate) use named_enum;

#[cfg(test)]
mod tests {
    named_enum! {
        /// A test enum.
        enum Fruit ("fruit") {
            /// An apple.
            Apple = "apple",
            /// A blood orange.
            BloodOrange = "blood_orange",
        }
    }

    #[test]
    fn names_round_trip_and_unknown_names_list_the_valid_ones() {
        for f in Fruit::ALL {
            assert_eq!(f.as_str().parse::<Fruit>(), Ok(*f));
            assert_eq!(serde_json::to_string(f).unwrap(), format!("\"{f}\""));
        }
        assert_eq!(Fruit::NAMES, ["apple", "blood_orange"]);
        let e = "pear".parse::<Fruit>().unwrap_err();
        assert_eq!(e.to_string(), "`pear` is not a valid fruit; expected one of: apple, blood_orange");
        assert!(serde_json::from_str::<Fruit>("\"pear\"").is_err());
    }
}
