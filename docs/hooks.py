"""MkDocs hooks of the site (mkdocs.yml, ``hooks``).

The pages write averages as ``<up . p>`` and ``<C_h>``, as the paper does. Markdown passes a
``<`` followed by a letter through as the start of an HTML tag, and the browser then hides the
text as an unknown element; so outside code and math, such a ``<`` becomes ``&lt;`` unless it
starts one of the few tags or links the pages really use.
"""

import re

#: Tags and autolinks left as they are: ``<br>``, ``<sup>``, ``<https://...>``, ...
TAGS = ("a", "img", "br", "sup", "sub", "div", "span", "details", "summary", "table", "tr", "td", "th", "code",
        "kbd", "em", "strong", "b", "i", "p", "ul", "ol", "li", "small", "figure", "figcaption")
KEPT = r"(?:https?:|mailto:|/?(?:" + "|".join(TAGS) + r")[\s>/])"
BARE = re.compile(r"<(?!" + KEPT + r")(?=[A-Za-z])")
#: Regions left untouched: fenced code, inline code, display and inline math.
PROTECTED = re.compile(r"(^(?P<fence>```|~~~).*?^(?P=fence)[^\n]*$|`[^`\n]+`|\$\$.*?\$\$|\\\(.*?\\\))", re.S | re.M)


def escape_bare_angles(markdown: str) -> str:
    out, last = [], 0
    for match in PROTECTED.finditer(markdown):
        out.append(BARE.sub("&lt;", markdown[last:match.start()]))
        out.append(match.group(0))
        last = match.end()
    out.append(BARE.sub("&lt;", markdown[last:]))
    return "".join(out)


def on_page_markdown(markdown, page, config, files):
    return escape_bare_angles(markdown)
