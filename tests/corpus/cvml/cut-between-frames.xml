<dataset>
<frame number="0"><objectlist>
<object id="1"><box h="4" w="2" xc="1" yc="1"/></object>
</objectlist></frame>
<frame number="1"><objectlist>
<object id="1"><box h="4" w="2" xc="2" yc="1"/></object>
</objectlist></frame>
