"""The page's script for its charts: the agents' check boxes and the axes that follow them.

Unticking an agent (an ``input.agent-toggle``) hides its elements in every chart of its
scenario's section and redraws each chart's axes for the agents left; ticking it again
brings both back. The charts (:mod:`rov_gym.eval.charts`) carry what the script needs as
data attributes, so that the script draws nothing the Python side did not also draw:

- every chart ``svg``: ``data-left``, ``data-right``, ``data-top``, ``data-bottom`` (the
  plot area in pixels) and ``data-domain`` (the x axis's data range, ``"lo hi"``; the
  error-effort chart also ``data-ydomain``), updated on each redraw; tick marks in
  ``g.xticks`` and ``g.yticks``;
- the task-cost chart (``svg.cost``): ``data-log`` (``1`` for a log axis) and ``data-xa``
  (the bars' left edge); a bar per agent, ``g.bar[data-agent]`` with ``data-v`` (``mean``
  or ``mean lo hi``), the visible bars re-laid in rank order;
- the error-effort chart (``svg.effort``, log axes): a ``g.point[data-agent]`` per agent
  with ``data-x`` and ``data-y`` (RMS thrust about the trim, depth MSE), ``data-xci`` and
  ``data-yci`` (intervals); the task-cost contours (``polyline.contour`` and their
  ``text.contour-label``, ``data-c`` the level, ``data-i`` the pair) redrawn from
  ``data-wz``, ``data-wt`` and ``data-trim`` (:func:`rov_gym.eval.plots.task_cost_weights`);
- the traces (``svg.trace``): a ``g.series[data-agent]`` per agent whose polylines carry
  their values in ``data-v``; panels with the same ``data-share`` (the thrusters T3 and T4)
  share one y axis.
"""

from __future__ import annotations

#: The script, inlined by :func:`rov_gym.eval.html.render_page` after the table sorting.
CHART_JS = """\
function niceStep(span){
  var step=Math.pow(10,Math.floor(Math.log10(span/4)));
  var fs=[1,2,5,10];for(var i=0;i<fs.length;i++){if(span/(step*fs[i])<=6){return step*fs[i];}}
  return step*10;
}
function Axis(lo,hi,a,b,log){
  if(log){lo=Math.log10(lo);hi=Math.log10(hi);}
  if(!(hi>lo)){lo-=1;hi+=1;}
  this.lo=lo;this.hi=hi;this.a=a;this.b=b;this.log=log;
}
Axis.prototype.px=function(v){
  var u=this.log?Math.log10(v):v;return this.a+(u-this.lo)/(this.hi-this.lo)*(this.b-this.a);
};
Axis.prototype.domain=function(){
  return this.log?[Math.pow(10,this.lo),Math.pow(10,this.hi)]:[this.lo,this.hi];
};
function roundSteps(lo,hi){
  var out=[],span=hi-lo,step=niceStep(span);
  for(var v=Math.ceil(lo/step)*step;v<=hi+1e-9*span;v+=step){out.push([v,String(+v.toPrecision(6))]);}
  return out;
}
Axis.prototype.ticks=function(){
  if(!this.log){return roundSteps(this.lo,this.hi);}
  var out=[];
  for(var d=Math.floor(this.lo);d<=Math.ceil(this.hi);d++){
    [1,2,5].forEach(function(f){
      var v=f*Math.pow(10,d),u=Math.log10(v);
      if(u>=this.lo-1e-9&&u<=this.hi+1e-9){out.push([v,String(+v.toPrecision(6))]);}
    },this);
  }
  return out.length>=3?out:roundSteps(Math.pow(10,this.lo),Math.pow(10,this.hi));  // a short range
};
function put(el,attrs){
  if(!el){return;}
  for(var k in attrs){var v=attrs[k];el.setAttribute(k,typeof v==='number'?v.toFixed(1):v);}
}
function drawTicks(svg,axis,which){
  var g=svg.querySelector('g.'+which+'ticks');if(!g){return;}
  var d=svg.dataset,ns=svg.namespaceURI,l=+d.left,r=+d.right,t=+d.top,b=+d.bottom;
  while(g.firstChild){g.removeChild(g.firstChild);}
  axis.ticks().forEach(function(tick){
    var p=axis.px(tick[0]),ln=document.createElementNS(ns,'line'),tx=document.createElementNS(ns,'text');
    if(which==='x'){put(ln,{x1:p,x2:p,y1:t,y2:b});put(tx,{x:p,y:b+15,'text-anchor':'middle'});}
    else{put(ln,{x1:l,x2:r,y1:p,y2:p});put(tx,{x:l-5,y:p+4,'text-anchor':'end'});}
    ln.setAttribute('stroke','#eee');tx.setAttribute('class','tick');tx.textContent=tick[1];
    g.appendChild(ln);g.appendChild(tx);
  });
}
function numbers(text){
  return (text||'').split(' ').filter(function(t){return t!=='';}).map(Number);
}
function bounds(vals){
  var lo=Infinity,hi=-Infinity;
  vals.forEach(function(v){if(isFinite(v)){if(v<lo){lo=v;}if(v>hi){hi=v;}}});
  return isFinite(lo)?[lo,hi]:null;
}
function rescaleCost(svg){
  var d=svg.dataset,log=d.log==='1',bars=[].slice.call(svg.querySelectorAll('g.bar:not(.hidden)'));
  var vals=[];bars.forEach(function(g){vals=vals.concat(numbers(g.dataset.v));});
  var lh=bounds(vals);if(!lh){return;}
  var x=new Axis(log?lh[0]/1.5:0,lh[1]*1.1,+d.xa,+d.right,log);
  drawTicks(svg,x,'x');svg.dataset.domain=x.domain().join(' ');
  var top=+d.top,band=(+d.bottom-top)/Math.max(1,bars.length),h=Math.min(16,band*0.6);
  var floor=x.domain()[0];
  bars.forEach(function(g,i){
    var cy=top+band*(i+0.5),v=numbers(g.dataset.v);
    put(g.querySelector('text'),{y:cy+4});
    if(isFinite(v[0])){put(g.querySelector('rect'),{x:x.a,y:cy-h/2,height:h,width:Math.max(0.5,x.px(v[0])-x.a)});}
    if(v.length>2){
      var a=x.px(Math.max(v[1],floor)),b=x.px(v[2]);
      put(g.querySelector('line.ci'),{x1:a,x2:b,y1:cy,y2:cy});
      put(g.querySelector('line.ci-lo'),{x1:a,x2:a,y1:cy-4,y2:cy+4});
      put(g.querySelector('line.ci-hi'),{x1:b,x2:b,y1:cy-4,y2:cy+4});
    }
  });
}
function rescaleEffort(svg){
  var d=svg.dataset,pts=[].slice.call(svg.querySelectorAll('g.point:not(.hidden)'));
  var xs=[],ys=[],pos=function(v){return v>0;};
  pts.forEach(function(g){
    var p=g.dataset;
    xs=xs.concat([+p.x].concat(numbers(p.xci)).filter(pos));
    ys=ys.concat([+p.y].concat(numbers(p.yci)).filter(pos));
  });
  var bx=bounds(xs),by=bounds(ys);if(!bx||!by){return;}
  var x=new Axis(bx[0]/1.6,bx[1]*1.6,+d.left,+d.right,true);
  var y=new Axis(by[0]/2,by[1]*2,+d.bottom,+d.top,true);
  drawTicks(svg,x,'x');drawTicks(svg,y,'y');
  svg.dataset.domain=x.domain().join(' ');svg.dataset.ydomain=y.domain().join(' ');
  pts.forEach(function(g){
    var p=g.dataset,px=x.px(+p.x),py=y.px(+p.y),xci=numbers(p.xci),yci=numbers(p.yci);
    put(g.querySelector('circle'),{cx:px,cy:py});
    put(g.querySelector('text'),{x:px+6,y:py-6});
    if(xci.length){put(g.querySelector('line.xci'),{x1:x.px(xci[0]),x2:x.px(xci[1]),y1:py,y2:py});}
    if(yci.length){put(g.querySelector('line.yci'),{x1:px,x2:px,y1:y.px(yci[0]),y2:y.px(yci[1])});}
  });
  var wz=+d.wz,wt=+d.wt,trim=+d.trim;
  svg.querySelectorAll('polyline.contour').forEach(function(pl){
    var c=+pl.dataset.c,path=[];
    for(var k=0;k<=80;k++){
      var xv=Math.pow(10,x.lo+(x.hi-x.lo)*k/80),yv=(c-2*wt*(xv*xv+trim*trim))/wz;
      if(yv<=0){break;}
      path.push([x.px(xv),y.px(yv)]);
    }
    var lab=svg.querySelector('text.contour-label[data-i="'+pl.dataset.i+'"]'),show=path.length>1;
    pl.classList.toggle('hidden',!show);if(lab){lab.classList.toggle('hidden',!show);}
    if(!show){return;}
    pl.setAttribute('points',path.map(function(q){return q[0].toFixed(1)+','+q[1].toFixed(1);}).join(' '));
    var at=path[Math.min(path.length-1,8)];put(lab,{x:at[0],y:at[1]-3});
  });
}
function rescaleTraces(svgs){
  var lines=[];
  svgs.forEach(function(svg){lines=lines.concat([].slice.call(svg.querySelectorAll('g.series:not(.hidden) polyline')));});
  var vals=[];lines.forEach(function(l){vals=vals.concat(numbers(l.dataset.v));});
  var lh=bounds(vals);if(!lh){return;}
  var pad=0.05*(lh[1]-lh[0])+1e-9;
  svgs.forEach(function(svg){
    var y=new Axis(lh[0]-pad,lh[1]+pad,+svg.dataset.bottom,+svg.dataset.top,false);
    svg.querySelectorAll('g.series:not(.hidden) polyline').forEach(function(l){
      var vs=numbers(l.dataset.v),pts=l.getAttribute('points').split(' ');
      l.setAttribute('points',pts.map(function(p,i){return p.split(',')[0]+','+y.px(vs[i]).toFixed(1);}).join(' '));
    });
    drawTicks(svg,y,'y');
  });
}
function rescaleSection(section){
  section.querySelectorAll('svg.cost').forEach(rescaleCost);
  section.querySelectorAll('svg.effort').forEach(rescaleEffort);
  var shared={};
  section.querySelectorAll('svg.trace').forEach(function(svg,i){
    var k=svg.dataset.share||('panel'+i);(shared[k]=shared[k]||[]).push(svg);
  });
  for(var k in shared){rescaleTraces(shared[k]);}
}
document.querySelectorAll('input.agent-toggle').forEach(function(box){
  box.addEventListener('change',function(){
    var section=box.closest('section');
    section.querySelectorAll('svg g[data-agent]').forEach(function(g){
      if(g.dataset.agent===box.dataset.agent){g.classList.toggle('hidden',!box.checked);}
    });
    rescaleSection(section);
  });
});
"""
