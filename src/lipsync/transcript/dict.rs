//! The CMU Pronouncing Dictionary (CMUdict 0.7b, BSD-style licence in `licenses/CMUDICT.txt`),
//! shipped compact: made by `scripts/make_cmudict.py`, stress dropped, variants equal without
//! stress merged, 843 kB.
//!
//! File layout (see the script): a header with three Huffman code tables, then one bit stream:
//! the words in byte order, front coded in blocks of `block` words (each word stores the length
//! of the prefix it shares with the one before, zero at a block start, then the rest with bit 7
//! set on its last byte), each followed by its pronunciations, one byte per phone
//! ([`Phone::index`]), bit 7 set on the last phone of a variant and bit 6 too on the last phone
//! of the last variant; every byte in the canonical Huffman code (RFC 1951 §3.2.2) of its kind
//! (prefix length, word byte, phone). The only index, built once on first use by reading the
//! stream through, is the bit offset of each block, which a binary search over the blocks'
//! first words then a scan of at most one block reads.

use std::cmp::Ordering;
use std::sync::OnceLock;

use super::phone::Phone;

/// The shipped dictionary file.
static CMUDICT: &[u8] = include_bytes!("cmudict.bin");

const MAGIC: &[u8; 8] = b"LPVXDIC2";
const HEADER_BYTES: usize = 16 + 3 * 256;
const LAST_BYTE: u8 = 0x80;
const LAST_VARIANT: u8 = 0x40;
const PHONE_BITS: u8 = 0x3f;
/// Longest word the file holds (the script checks words are shorter than 128 bytes).
const MAX_WORD_BYTES: usize = 128;
/// Longest code the script writes.
const MAX_CODE_BITS: usize = 24;

/// Codes up to this long are decoded by one table look-up.
const FAST_BITS: usize = 10;

/// A canonical Huffman decoder: a table for the short codes, the counting decoder of zlib's
/// `puff.c` for the rest.
struct Huffman {
    /// Number of codes of each length.
    counts: [u32; MAX_CODE_BITS + 1],
    /// Symbols by code length, then value.
    symbols: Vec<u8>,
    /// For every FAST_BITS-bit string, `length << 8 | symbol` of the code it starts with, 0
    /// when that code is longer.
    fast: Vec<u16>,
}

impl Huffman {
    /// The code of `lengths` (one per byte value, 0 for unused); `None` if over-subscribed.
    fn new(lengths: &[u8]) -> Option<Huffman> {
        let mut counts = [0u32; MAX_CODE_BITS + 1];
        for &l in lengths {
            *counts.get_mut(usize::from(l))? += 1;
        }
        counts[0] = 0;
        // Kraft: no more codes of each length than are left.
        let mut left: i64 = 1;
        for &c in &counts[1..] {
            left = 2 * left - i64::from(c);
            if left < 0 {
                return None;
            }
        }
        let mut symbols = Vec::with_capacity(256);
        for len in 1..=MAX_CODE_BITS {
            for (s, &l) in lengths.iter().enumerate() {
                if usize::from(l) == len {
                    symbols.push(s as u8);
                }
            }
        }
        // Canonical codes in order (RFC 1951 §3.2.2); Kraft above keeps them inside the table.
        let mut fast = vec![0u16; 1 << FAST_BITS];
        let (mut code, mut k) = (0usize, 0usize);
        for (len, &count) in counts.iter().enumerate().skip(1) {
            for _ in 0..count {
                if len <= FAST_BITS {
                    let first = code << (FAST_BITS - len);
                    let entry = (len as u16) << 8 | u16::from(symbols[k]);
                    fast[first..first + (1 << (FAST_BITS - len))].fill(entry);
                }
                code += 1;
                k += 1;
            }
            code <<= 1;
        }
        Some(Huffman {
            counts,
            symbols,
            fast,
        })
    }
}

/// Reads entries from the bit stream.
struct Cursor<'a> {
    dict: &'a Dictionary,
    /// Bit position in `dict.stream`.
    bit: usize,
}

impl Cursor<'_> {
    fn bit(&mut self) -> Option<u32> {
        let byte = *self.dict.stream.get(self.bit >> 3)?;
        let b = (byte >> (7 - (self.bit & 7))) & 1;
        self.bit += 1;
        Some(u32::from(b))
    }

    /// The next byte, in the code `h`.
    fn byte(&mut self, h: usize) -> Option<u8> {
        let h = &self.dict.codes[h];
        // The next FAST_BITS bits (zeros past the end).
        let at = self.bit >> 3;
        let byte = |i: usize| u32::from(self.dict.stream.get(at + i).copied().unwrap_or(0));
        let window = byte(0) << 16 | byte(1) << 8 | byte(2);
        let peek = (window >> (24 - (self.bit & 7) - FAST_BITS)) as usize & ((1 << FAST_BITS) - 1);
        let entry = h.fast[peek];
        if entry != 0 {
            let len = usize::from(entry >> 8);
            if self.bit + len > 8 * self.dict.stream.len() {
                return None;
            }
            self.bit += len;
            return Some(entry as u8);
        }
        let (mut code, mut first, mut index) = (0u32, 0u32, 0u32);
        for &count in &h.counts[1..] {
            code |= self.bit()?;
            if code < first + count {
                return h.symbols.get((index + code - first) as usize).copied();
            }
            index += count;
            first = (first + count) << 1;
            code <<= 1;
        }
        None
    }

    /// Reads the next word into `word` (its shared prefix is already there); returns its length.
    fn word(&mut self, word: &mut [u8; MAX_WORD_BYTES]) -> Option<usize> {
        let mut len = usize::from(self.byte(0)?);
        loop {
            let b = self.byte(1)?;
            *word.get_mut(len)? = b & !LAST_BYTE;
            len += 1;
            if b & LAST_BYTE != 0 {
                return Some(len);
            }
        }
    }

    /// Skips the pronunciations of the entry.
    fn skip_pronunciations(&mut self) -> Option<()> {
        loop {
            let b = self.byte(2)?;
            if b & (LAST_BYTE | LAST_VARIANT) == LAST_BYTE | LAST_VARIANT {
                return Some(());
            }
        }
    }

    /// Reads the pronunciations of the entry.
    fn pronunciations(&mut self) -> Option<Vec<Vec<Phone>>> {
        let mut all = Vec::new();
        let mut one = Vec::new();
        loop {
            let b = self.byte(2)?;
            let phone =
                Phone::from_index(usize::from(b & PHONE_BITS)).filter(|p| *p != Phone::Sil)?;
            one.push(phone);
            if b & LAST_BYTE != 0 {
                all.push(std::mem::take(&mut one));
                if b & LAST_VARIANT != 0 {
                    return Some(all);
                }
            }
        }
    }
}

/// A read-only pronouncing dictionary over a file in the layout above.
pub(crate) struct Dictionary {
    /// The coded entries.
    stream: &'static [u8],
    /// The codes of prefix lengths, word bytes and phones.
    codes: [Huffman; 3],
    #[cfg_attr(not(test), allow(dead_code))] // the tests walk every entry
    entries: usize,
    /// Bit offset of the first entry of each block.
    blocks: Vec<u32>,
}

/// The shipped CMU Pronouncing Dictionary, its index built on first use.
pub(crate) fn cmudict() -> &'static Dictionary {
    static DICT: OnceLock<Dictionary> = OnceLock::new();
    DICT.get_or_init(|| Dictionary::new(CMUDICT).expect("the shipped cmudict.bin is well formed"))
}

impl Dictionary {
    /// Reads the header and indexes the blocks; `None` when the file is not in the layout.
    fn new(data: &'static [u8]) -> Option<Dictionary> {
        if data.len() < HEADER_BYTES || &data[..8] != MAGIC {
            return None;
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
        let entries = u32_at(8) as usize;
        let block = u32_at(12) as usize;
        if block == 0 {
            return None;
        }
        let table = |k: usize| Huffman::new(&data[16 + 256 * k..16 + 256 * (k + 1)]);
        let mut dict = Dictionary {
            stream: &data[HEADER_BYTES..],
            codes: [table(0)?, table(1)?, table(2)?],
            entries,
            blocks: Vec::with_capacity(entries.div_ceil(block)),
        };
        let mut blocks = Vec::with_capacity(entries.div_ceil(block));
        let mut cursor = Cursor {
            dict: &dict,
            bit: 0,
        };
        let mut word = [0u8; MAX_WORD_BYTES];
        for n in 0..entries {
            if n % block == 0 {
                blocks.push(u32::try_from(cursor.bit).ok()?);
                let at = cursor.bit;
                if cursor.byte(0)? != 0 {
                    return None;
                }
                cursor.bit = at;
            }
            cursor.word(&mut word)?;
            cursor.skip_pronunciations()?;
        }
        // Nothing but padding after the last entry.
        if cursor.bit.div_ceil(8) != dict.stream.len() {
            return None;
        }
        dict.blocks = blocks;
        Some(dict)
    }

    fn cursor(&self, block: usize) -> Cursor<'_> {
        Cursor {
            dict: self,
            bit: self.blocks[block] as usize,
        }
    }

    /// Number of words.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.entries
    }

    /// Every pronunciation of `word` (lower case ASCII as the dictionary spells it, e.g.
    /// `don't`, `u.s.`), in the dictionary's order; empty when the word is not in it.
    pub(crate) fn lookup(&self, word: &str) -> Vec<Vec<Phone>> {
        let key = word.as_bytes();
        if key.is_empty() || key.len() >= MAX_WORD_BYTES {
            return Vec::new();
        }
        let mut buf = [0u8; MAX_WORD_BYTES];
        // The first block whose first word is greater than the key; the key is in the one
        // before it if anywhere.
        let (mut lo, mut hi) = (0, self.blocks.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let len = self.cursor(mid).word(&mut buf).unwrap_or(0);
            if buf[..len].cmp(key) != Ordering::Greater {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let Some(b) = lo.checked_sub(1) else {
            return Vec::new();
        };
        let mut c = self.cursor(b);
        let end = self
            .blocks
            .get(b + 1)
            .map_or(8 * self.stream.len(), |&o| o as usize);
        while c.bit < end {
            let Some(len) = c.word(&mut buf) else {
                return Vec::new();
            };
            match buf[..len].cmp(key) {
                Ordering::Equal => return c.pronunciations().unwrap_or_default(),
                Ordering::Greater => return Vec::new(),
                Ordering::Less => {
                    if c.skip_pronunciations().is_none() {
                        return Vec::new();
                    }
                }
            }
        }
        Vec::new()
    }

    /// Whether `word` is in the dictionary.
    pub(crate) fn contains(&self, word: &str) -> bool {
        !self.lookup(word).is_empty()
    }

    /// Every entry, in byte order of the words: `f(word, pronunciations)`.
    #[cfg(test)]
    pub(crate) fn for_each(&self, mut f: impl FnMut(&str, Vec<Vec<Phone>>)) {
        let mut c = Cursor { dict: self, bit: 0 };
        let mut buf = [0u8; MAX_WORD_BYTES];
        for _ in 0..self.entries {
            let Some(len) = c.word(&mut buf) else {
                return;
            };
            let Some(prons) = c.pronunciations() else {
                return;
            };
            if let Ok(w) = std::str::from_utf8(&buf[..len]) {
                f(w, prons);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phones(s: &str) -> Vec<Phone> {
        s.split_whitespace()
            .map(|p| Phone::from_arpabet(p).unwrap())
            .collect()
    }

    #[test]
    fn the_shipped_dictionary_has_every_word_and_variant() {
        let d = cmudict();
        // CMUdict 0.7b of the cmudict 1.1.3 package: 126,052 words, 134,860 pronunciations
        // once stress is dropped (scripts/make_cmudict.py prints both).
        assert_eq!(d.len(), 126_052);
        let mut words = 0;
        let mut prons = 0;
        let mut previous = String::new();
        d.for_each(|w, p| {
            assert!(w > previous.as_str(), "{w} after {previous}");
            previous = w.to_owned();
            words += 1;
            prons += p.len();
            assert!(p.iter().all(|v| !v.is_empty()));
        });
        assert_eq!((words, prons), (126_052, 134_860));
    }

    #[test]
    fn lookups_give_the_dictionarys_pronunciations() {
        let d = cmudict();
        assert_eq!(
            d.lookup("hello"),
            [phones("HH AH L OW"), phones("HH EH L OW")]
        );
        // Both readings of "read", present and past.
        assert_eq!(d.lookup("read"), [phones("R EH D"), phones("R IY D")]);
        assert_eq!(d.lookup("don't"), [phones("D OW N T"), phones("D OW N")]);
        assert_eq!(d.lookup("o'clock"), [phones("AH K L AA K")]);
        assert_eq!(d.lookup("rock'n'roll"), [phones("R AA K AH N R OW L")]);
        assert_eq!(d.lookup("nineteen"), [phones("N AY N T IY N")]);
        assert_eq!(d.lookup("u.s."), [phones("Y UW EH S")]);
        assert_eq!(d.lookup("x."), [phones("EH K S"), phones("AE K S")]);
        // The first and last words of the file, and words at block edges.
        assert_eq!(d.lookup("'bout"), [phones("B AW T")]);
        assert!(!d.lookup("zywicki").is_empty());
        for missing in [
            "",
            "zorblax",
            "Hello",
            "hell0",
            "aaaaaaaaaaaaaaaaaaaaaaaaa",
            "~",
            "\u{e9}",
        ] {
            assert!(d.lookup(missing).is_empty(), "{missing:?}");
        }
        assert!(d.lookup(&"a".repeat(200)).is_empty());
    }

    /// Every word the file holds is found by `lookup` with exactly the pronunciations the
    /// sequential read gives, so the block index and the search agree everywhere.
    #[test]
    fn every_word_is_found_by_the_binary_search() {
        let d = cmudict();
        let mut n = 0;
        d.for_each(|w, p| {
            assert_eq!(d.lookup(w), p, "{w}");
            n += 1;
        });
        assert_eq!(n, d.len());
    }

    #[test]
    fn a_malformed_file_is_refused() {
        fn leak(v: Vec<u8>) -> &'static [u8] {
            Box::leak(v.into_boxed_slice())
        }
        // One word "a" with the phone AH, each byte kind with a one-symbol code of length 1:
        // prefix 0 → bit 0; 'a' | 0x80 → bit 0; AH | 0xc0 → bit 0.
        let file = |entries: u32, codes: [(u8, u8); 3], stream: &[u8]| {
            let mut f = b"LPVXDIC2".to_vec();
            f.extend_from_slice(&entries.to_le_bytes());
            f.extend_from_slice(&16u32.to_le_bytes());
            for (symbol, len) in codes {
                let mut t = [0u8; 256];
                t[usize::from(symbol)] = len;
                f.extend_from_slice(&t);
            }
            f.extend_from_slice(stream);
            leak(f)
        };
        let good = [(0, 1), (0xe1, 1), (0xc2, 1)];
        let d = Dictionary::new(file(1, good, &[0])).unwrap();
        assert_eq!(d.lookup("a"), [vec![Phone::AH]]);
        assert!(d.lookup("b").is_empty());
        assert!(Dictionary::new(leak(Vec::new())).is_none());
        assert!(Dictionary::new(file(1, good, &[])).is_none(), "cut short");
        assert!(
            Dictionary::new(file(1, good, &[0, 0])).is_none(),
            "a byte left over"
        );
        assert!(
            Dictionary::new(file(3, good, &[0])).is_none(),
            "more entries than bits"
        );
        // A phone byte that is not the last of its word never ends the entry.
        assert!(Dictionary::new(file(1, [(0, 1), (0xe1, 1), (0x82, 1)], &[0])).is_none());
        // Over-subscribed code lengths.
        let mut f = file(1, good, &[0]).to_vec();
        f[16 + 1] = 1;
        f[16 + 2] = 1;
        assert!(Dictionary::new(leak(f)).is_none());
    }
}
