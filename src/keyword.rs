//! Words from a fixed list (`measure = "rss"`, `--criterion d-optimal`): one table per enum
//! gives its parsing from the command line, its reading from a problem file and its messages.

/// An enum named by one word per value.
pub(crate) trait Keyword: Sized + Copy + PartialEq + 'static {
    /// What a message calls it (`measure`).
    const WHAT: &'static str;
    /// Each word and its value, in the order a message lists them.
    const WORDS: &'static [(&'static str, Self)];

    /// The value of `word`, if it is one of [`Self::WORDS`].
    fn from_word(word: &str) -> Option<Self> {
        Self::WORDS
            .iter()
            .find(|(w, _)| *w == word)
            .map(|&(_, v)| v)
    }

    /// The word of this value.
    ///
    /// # Panics
    /// If the table leaves the value out: a table must name every value of its enum.
    fn word(self) -> &'static str {
        Self::WORDS
            .iter()
            .find(|(_, v)| *v == self)
            .map(|&(w, _)| w)
            .expect("a keyword table names every value of its enum")
    }

    /// The words as a message lists them, each between `quote`s: "`paper`, `worst-case` or
    /// `rss`".
    fn listed(quote: &str) -> String {
        let mut out = String::new();
        for (i, (word, _)) in Self::WORDS.iter().enumerate() {
            out += match i {
                0 => "",
                i if i + 1 == Self::WORDS.len() => " or ",
                _ => ", ",
            };
            out += &format!("{quote}{word}{quote}");
        }
        out
    }

    /// [`Self::from_word`], or "unknown measure \"x\": expected paper, worst-case or rss".
    fn parse(s: &str) -> Result<Self, String> {
        Self::from_word(s).ok_or_else(|| {
            format!(
                "unknown {} {s:?}: expected {}",
                Self::WHAT,
                Self::listed("")
            )
        })
    }
}

/// `keywords!(Measure "measure": Paper "paper", WorstCase "worst-case", Rss "rss")`: the
/// [`Keyword`] table of an enum and its `FromStr` by it; `keywords!(display Group ...)` also
/// displays each value as its word.
macro_rules! keywords {
    (display $ty:ident $what:literal: $($rest:tt)*) => {
        $crate::keyword::keywords!($ty $what: $($rest)*);

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::keyword::Keyword::word(*self))
            }
        }
    };
    ($ty:ident $what:literal: $($variant:ident $word:literal),+ $(,)?) => {
        impl $crate::keyword::Keyword for $ty {
            const WHAT: &'static str = $what;
            const WORDS: &'static [(&'static str, Self)] = &[$(($word, $ty::$variant)),+];
        }

        impl std::str::FromStr for $ty {
            type Err = String;

            /// One of the words of the enum's table.
            fn from_str(s: &str) -> Result<Self, String> {
                <$ty as $crate::keyword::Keyword>::parse(s)
            }
        }
    };
}
pub(crate) use keywords;

#[cfg(test)]
mod tests {
    use super::Keyword;
    use crate::measures::Measure;

    #[test]
    fn words_parse_list_and_name_their_values() {
        assert_eq!("worst-case".parse::<Measure>(), Ok(Measure::WorstCase));
        assert_eq!(Measure::Rss.word(), "rss");
        assert_eq!(Measure::listed("`"), "`paper`, `worst-case` or `rss`");
        assert_eq!(
            "max".parse::<Measure>(),
            Err("unknown measure \"max\": expected paper, worst-case or rss".to_string())
        );
    }
}
