#!/usr/bin/env python3
"""make_report.py DATA.json OUT.html [--three PATH] [--chart PATH]

A stand-in for the C++ report writer (tests and development only): writes the self-contained HTML
report, byte for byte in the writer's layout, from the files on disk — three.js and Chart.js from
/usr/share/javascript (Debian's libjs-three, libjs-chart.js), report.css and report.js from
src/cli/report/. Standard library only.
"""
import html
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REPORT_DIR = os.path.join(ROOT, 'src', 'cli', 'report')
THREE = '/usr/share/javascript/three/three.min.js'
CHART = '/usr/share/javascript/chart.js/chart.min.js'


def read(path):
    with open(path, encoding='utf-8') as f:
        return f.read()


def page(data_text, title, css, three, chart, js):
    """The report page. data_text is the JSON; every "</" in it is written as "<\\/" so that the
    data cannot close its <script> element (JSON reads "\\/" as "/")."""
    return ('<!doctype html><html><head><meta charset="utf-8"><title>' + html.escape(title) +
            '</title><style>' + css + '</style></head>\n'
            '<body><div id="gmapp-report"></div>\n'
            '<script type="application/json" id="gmapp-data">' + data_text.replace('</', '<\\/') + '</script>\n'
            '<script>' + three + '</script>\n'
            '<script>' + chart + '</script>\n'
            '<script>' + js + '</script>\n'
            '</body></html>\n')


def main():
    args, opts = [], {'--three': THREE, '--chart': CHART}
    it = iter(sys.argv[1:])
    for a in it:
        if a in opts:
            opts[a] = next(it)
        else:
            args.append(a)
    if len(args) != 2:
        sys.exit(__doc__)
    data_text = read(args[0])
    title = json.loads(data_text).get('title', 'gmapp report')
    for lib in (opts['--three'], opts['--chart']):
        if not os.path.exists(lib):
            sys.exit('make_report.py: %s is missing (apt-get install libjs-three libjs-chart.js)' % lib)
    out = page(data_text, title, read(os.path.join(REPORT_DIR, 'report.css')), read(opts['--three']),
               read(opts['--chart']), read(os.path.join(REPORT_DIR, 'report.js')))
    with open(args[1], 'w', encoding='utf-8') as f:
        f.write(out)


if __name__ == '__main__':
    main()
