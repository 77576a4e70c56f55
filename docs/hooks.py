"""MkDocs hooks of the site (mkdocs.yml, ``hooks``): the pages are written to read well as plain
Markdown on a repository's web view too, whose dialect differs from Python-Markdown's in three
places that this hook bridges before the page is converted.

- Averages are written ``<up . p>`` and ``<C_h>``, as the paper does. Python-Markdown passes a
  ``<`` followed by a letter through as the start of an HTML tag, and the browser then hides
  the text as an unknown element; outside code and math such a ``<`` becomes ``&lt;``, unless it
  starts one of the few tags or links the pages really use.
- ``z_*`` and ``I_*`` (the target depth, the isolume intensity): a bare ``*`` after ``_`` would
  open emphasis; it is escaped.
- Lists: Python-Markdown wants a blank line before a list and four spaces before a nested
  item, where the pages have neither; both are added.

The docstrings name code with Sphinx's roles (:class:`~warp_dvm.light.LocalLight`), which read
well in the source and in ``help()``; on the API pages the role is dropped and a ``~`` name
shortened to its last part, as Sphinx shows it.
"""

import re

#: Tags and autolinks left as they are: ``<br>``, ``<sup>``, ``<https://...>``, ...
TAGS = ("a", "img", "br", "sup", "sub", "div", "span", "details", "summary", "table", "tr", "td", "th", "code",
        "kbd", "em", "strong", "b", "i", "p", "ul", "ol", "li", "small", "figure", "figcaption")
KEPT = r"(?:https?:|mailto:|/?(?:" + "|".join(TAGS) + r")[\s>/])"
BARE = re.compile(r"<(?!" + KEPT + r")(?=[A-Za-z])")
STAR = re.compile(r"(?<=_)\*")
#: Regions left untouched: fenced code, inline code, display and inline math.
PROTECTED = re.compile(r"(^(?P<fence>```|~~~).*?^(?P=fence)[^\n]*$|`[^`\n]+`|\$\$.*?\$\$|\\\(.*?\\\))", re.S | re.M)
ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|data|attr|obj|exc):(?=<code>)")
SHORT = re.compile(r"<code>~(?:\w+\.)*(\w+)</code>")
ITEM = re.compile(r"^( *)([-*+]|\d+\.) ")
FENCE = re.compile(r"^ *(```|~~~)")


def escape_text(markdown: str) -> str:
    """``<`` before a letter and ``*`` after ``_``, escaped outside code and math."""
    def fix(text):
        return STAR.sub(r"\\*", BARE.sub("&lt;", text))

    out, last = [], 0
    for match in PROTECTED.finditer(markdown):
        out.append(fix(markdown[last:match.start()]))
        out.append(match.group(0))
        last = match.end()
    out.append(fix(markdown[last:]))
    return "".join(out)


def fix_lists(markdown: str) -> str:
    """A blank line before a list that follows a paragraph line; nested items indented by two
    or three spaces moved to four."""
    out, in_list, in_fence, previous = [], False, False, ""
    for line in markdown.split("\n"):
        if FENCE.match(line):
            in_fence = not in_fence
        item = None if in_fence else ITEM.match(line)
        if item:
            indent = len(item.group(1))
            if not in_list and previous.strip() and indent == 0:
                out.append("")
            if in_list and indent in (2, 3):
                line = "    " + line[indent:]
            in_list = True
        elif not line.strip():
            pass
        elif not line.startswith(" ") and not previous.strip():
            in_list = False  # a paragraph after a blank line ends the list
        if line.startswith("#"):
            in_list = False
        out.append(line)
        previous = line
    return "\n".join(out)


def on_page_markdown(markdown, page, config, files):
    return fix_lists(escape_text(markdown))


def on_page_content(html, page, config, files):
    return SHORT.sub(r"<code>\1</code>", ROLE.sub("", html))
