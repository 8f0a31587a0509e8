"""English words from WordNet: the base forms of an inflected word, and the words of a concept's senses.

WordNet 3.0 comes from Debian's `wordnet-base` (`/usr/share/wordnet`, `make setup` installs it; set
`URI_WORDNET` to read another copy of its database files) and is read with nltk's WordNet reader. The
Debian package lacks the `lexnames` file nltk opens first; its 45 lexicographer files are WordNet's fixed
list (lexnames(5WN)), given here.

A game names its concepts by seeds: a word or phrase (`"block"`, `"cut off"`), which matches in any of its
inflections ("blocked", "cuts off"), or a WordNet sense (`"stop.v.03"`), which adds every word of that
synonym set. `Concepts` turns the seeds into a lookup over the base forms of a text's words.
"""

from __future__ import annotations

import functools
import io
import itertools
import os
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

_LEXNAMES = (
    "adj.all adj.pert adv.all noun.Tops noun.act noun.animal noun.artifact noun.attribute noun.body noun.cognition "
    "noun.communication noun.event noun.feeling noun.food noun.group noun.location noun.motive noun.object noun.person "
    "noun.phenomenon noun.plant noun.possession noun.process noun.quantity noun.relation noun.shape noun.state "
    "noun.substance noun.time verb.body verb.change verb.cognition verb.communication verb.competition "
    "verb.consumption verb.contact verb.creation verb.emotion verb.motion verb.perception verb.possession "
    "verb.social verb.stative verb.weather adj.ppl"
).split()
_SENSE = re.compile(r"^[a-z_\-']+\.[nvars]\.\d\d$")


def wordnet_dir() -> Path:
    return Path(os.environ.get("URI_WORDNET", "/usr/share/wordnet"))


@functools.cache
def wordnet() -> Any:
    """nltk's WordNet reader over the database files of `wordnet_dir()`."""
    root = wordnet_dir()
    if not (root / "data.noun").is_file() or not (root / "index.verb").is_file():
        raise RuntimeError(f"WordNet's database files are not in {root}: install Debian's wordnet-base "
                           "(`make setup` does) or point URI_WORDNET at a folder holding data.noun, index.verb ...")
    import nltk.data
    from nltk.corpus.reader.wordnet import WordNetCorpusReader

    class _Reader(WordNetCorpusReader):
        def open(self, fileid: str) -> Any:
            if fileid == "lexnames":
                return io.StringIO("".join(f"{i:02d} {name} 0\n" for i, name in enumerate(_LEXNAMES)))
            return super().open(fileid)

        def map_wn(self, version: str = "wordnet") -> None:
            return None  # only WordNet 3.0 is read: no mapping to another version

    if str(root) not in nltk.data.path:
        nltk.data.path.append(str(root))  # nltk reads corpora only under its data path
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")    # "multilingual functions are not available": none are used
        return _Reader(str(root), None)


@functools.lru_cache(maxsize=65536)
def base_forms(word: str) -> frozenset[str]:
    """The word and its base forms as a noun, verb, adjective or adverb ("took" -> take, "boxes" -> box)."""
    if not word[:1].isalpha():
        return frozenset((word,))
    wn = wordnet()
    return frozenset({word, *(form for pos in "nvar" for form in wn._morphy(word, pos))})


@functools.lru_cache(maxsize=65536)
def is_noun(word: str) -> bool:
    """Whether WordNet knows the word, in any inflection, as a noun ("cell", "boxes"; not "and", "quickly")."""
    return word[:1].isalpha() and bool(wordnet()._morphy(word, "n"))


def seed_words(seed: str) -> list[str]:
    """The words a seed stands for: a sense's synonyms ("stop.v.03" -> stop, halt, block, kibosh) or the seed
    itself; phrases with spaces."""
    seed = seed.strip().lower()
    if not _SENSE.match(seed):
        return [seed]
    from nltk.corpus.reader.wordnet import WordNetError

    try:
        synset = wordnet().synset(seed)
    except WordNetError as e:
        raise ValueError(f"{seed!r} is not a WordNet 3.0 sense ({e})") from None
    return [lemma.name().replace("_", " ").lower() for lemma in synset.lemmas()]


class Concepts:
    """A lookup from word sequences, by their base forms, to concepts; the first concept to claim a word keeps it."""

    def __init__(self, seeds: Mapping[str, Sequence[str]]):
        self.keys: dict[tuple[str, ...], str] = {}
        for concept, items in seeds.items():
            if isinstance(items, str):
                raise TypeError(f"the seeds of concept {concept!r} must be a sequence of words or senses, not a string")
            for item in items:
                for phrase in seed_words(item):
                    self.keys.setdefault(tuple(phrase.split()), concept)
        self.longest = max((len(k) for k in self.keys), default=0)

    def lookup(self, words: Sequence[str]) -> str:
        """The concept of these words read as one phrase, or ""."""
        if tuple(words) in self.keys:
            return self.keys[tuple(words)]
        for combo in itertools.product(*(sorted(base_forms(w)) for w in words)):
            if combo in self.keys:
                return self.keys[combo]
        return ""

    def match(self, words: Sequence[str]) -> Iterable[tuple[int, int, str]]:
        """(start, stop, concept) for the longest phrases, left to right, of a list of words."""
        i = 0
        while i < len(words):
            for n in range(min(self.longest, len(words) - i), 0, -1):
                concept = self.lookup(words[i:i + n])
                if concept:
                    yield i, i + n, concept
                    i += n
                    break
            else:
                i += 1
